"""Lets the solver tests import their helpers (brute force, strategies) under --import-mode=importlib."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
