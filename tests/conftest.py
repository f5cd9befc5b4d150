import pytest
import torch

from adhoc_torchrl.experiment.config import compose_config  # noqa: F401  (test_run_handling imports it from here)

torch.set_num_threads(1)


@pytest.fixture
def generator():
    return torch.Generator().manual_seed(1234)
