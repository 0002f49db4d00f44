"""A process's torch threads (``--threads``)."""

import pytest
import torch

from larl.threads import cores, use_threads


def test_use_threads_sets_torch_threads_and_zero_leaves_the_setting_alone():
    before = torch.get_num_threads()
    try:
        assert use_threads(cores()) == cores() == torch.get_num_threads()
        assert use_threads(1) == 1 and torch.get_num_threads() == 1
        assert use_threads(0) == 1 == torch.get_num_threads()  # e.g. tests/conftest.py's one thread stays
    finally:
        torch.set_num_threads(before)
    with pytest.raises(ValueError, match="threads must be >= 0"):
        use_threads(-1)
