"""Make the controller tests' shared references (``control_support``) importable in importlib mode."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
