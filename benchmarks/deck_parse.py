"""Parse time of a 10,000-line deck (the lines of decks/in.pentagons,
repeated), and the time of a whole --check of it.

    python benchmarks/deck_parse.py [LINES]

Prints the lark grammar load time (cached), the parse time (text -> Lines)
and the check time (parse + substitution + schema validation of every line).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from deckrun.deck.parser import _deck_parser, parse_text
from deckrun.interpreter import Interpreter

ROOT = Path(__file__).resolve().parents[1]


def make_deck(n_lines: int) -> str:
    body = [line for line in (ROOT / "decks" / "in.pentagons").read_text().splitlines()
            if line and not line.startswith(("variable", "#", "run"))]
    head = ["variable   N      index 500", "variable   mu     index 0.4", "variable   E      equal 1.0e6"]
    lines = head[:]
    while len(lines) < n_lines:
        lines.extend(body)
    return "\n".join(lines[:n_lines]) + "\n"


def best_of(fn, repeat: int = 3) -> tuple[float, float]:
    """Best wall-clock and best CPU time (s) of ``repeat`` calls; the CPU time
    is the steadier figure on a shared machine."""
    wall, cpu = [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return min(wall), min(cpu)


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 10_000
    text = make_deck(n)
    t0 = time.perf_counter()
    _deck_parser()
    load = time.perf_counter() - t0
    words = sum(len(line.split()) for line in text.splitlines())
    parse = best_of(lambda: parse_text(text, "bench.deck"))
    check = best_of(lambda: Interpreter(check=True).run_text(text, "bench.deck"), repeat=1)
    print(f"deck: {n} lines, {words} words, {len(text)} bytes")
    print(f"grammar load (lark cache): {load * 1e3:.1f} ms")
    print(f"parse (text -> Lines), best of 3: {parse[0]:.3f} s wall, {parse[1]:.3f} s CPU "
          f"({parse[1] / n * 1e6:.0f} us/line)")
    print(f"--check (parse + substitute + validate every line): {check[0]:.3f} s wall, {check[1]:.3f} s CPU")


if __name__ == "__main__":
    main()
