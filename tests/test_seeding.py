import pytest
import torch

from adhoc_torchrl.seeding import STREAMS, evaluation_seed, stream, stream_seed


@pytest.mark.parametrize("seed", [0, 1, 7, 123456])
def test_no_two_streams_of_a_run_start_equal(seed):
    seeds = [stream_seed(seed, purpose) for purpose in STREAMS] + [evaluation_seed(seed, c) for c in (1, 50, 200)]
    assert len(set(seeds)) == len(seeds)
    draws = [tuple(torch.randint(2**31, (4,), generator=stream(seed, purpose)).tolist()) for purpose in STREAMS]
    assert len(set(draws)) == len(draws)


def test_streams_are_a_function_of_the_seed_alone():
    first = torch.rand(3, generator=stream(5, "agent"))
    assert torch.equal(first, torch.rand(3, generator=stream(5, "agent")))
    assert not torch.equal(first, torch.rand(3, generator=stream(6, "agent")))


def test_unknown_stream_is_a_clear_error():
    with pytest.raises(ValueError, match="stream 'weights' is unknown: choose one of env, agent"):
        stream_seed(0, "weights")
