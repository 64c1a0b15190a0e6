import sys
from pathlib import Path

# the regression helpers live beside the tests (regression_runs.py)
sys.path.insert(0, str(Path(__file__).parent))
