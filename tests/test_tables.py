"""The process's shared tables (adhoc_torchrl/tables.py): built once per key, and as normal
tensors even when first asked for inside inference mode."""
import torch

from adhoc_torchrl.tables import cached_table


def test_a_table_is_built_once_per_key_and_never_as_an_inference_tensor():
    built = []

    @cached_table
    def table(size: int) -> torch.Tensor:
        built.append(size)
        return torch.zeros(size)

    with torch.inference_mode():
        inside = table(3)
    assert not inside.is_inference()
    inside[0] = 1.0  # outside inference mode: an inference tensor would refuse this
    assert table(3) is inside and table(4) is not inside and built == [3, 4]
