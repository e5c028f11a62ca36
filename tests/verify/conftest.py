"""Lets the verification tests import their shared planted defects (plants.py) under --import-mode=importlib."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
