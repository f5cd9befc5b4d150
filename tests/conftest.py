import sys
from pathlib import Path

import pytest
import torch

from adhoc_torchrl.experiment.config import compose_config  # noqa: F401  (tests import it from here)

# tests/reference.py, the pure-Python oracle, is imported as `reference`.
sys.path.insert(0, str(Path(__file__).resolve().parent))

torch.set_num_threads(1)


@pytest.fixture
def generator():
    return torch.Generator().manual_seed(1234)

