"""``dump walls``: the walls as segments (``.vtp``)."""

from __future__ import annotations

from deckrun.driver.dumps.registry import DumpStyle, register


@register
class WallsDump(DumpStyle):
    """Each wall as a segment (box walls clipped to the box), with cell
    data ``normal_force`` (N/m) and ``wall`` (its index;
    ``observe.wall_segments``)."""

    name = "walls"
    suffix = ".vtp"
    doc = ("each wall as a segment (box walls clipped to the box), with cell data "
           "``normal_force`` and ``wall``")

    def write(self, path, engine, ref, context) -> None:
        from deckrun.io.vtk_output import write_walls_vtp
        from deckrun.driver import observe

        seg, data = observe.wall_segments(engine, ref)
        write_walls_vtp(path, seg, cell_data=data, time=engine.time)
