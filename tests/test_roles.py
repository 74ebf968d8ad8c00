"""One Role for the env, the planner and the policies; its labels are the files' spelling."""

from __future__ import annotations

import numpy as np
import pytest

from gatherzoo.mission import world
from gatherzoo.scenario.roles import Role


def test_the_env_uses_the_one_role() -> None:
    assert world.Role is Role
    roles = np.array([Role.WORKER, Role.COLLECTOR], dtype=np.int8)
    assert roles.tolist() == [0, 1]  # the world's int8 role array and the numba kernels


@pytest.mark.parametrize("value", ["worker", "WORKER", "Worker", Role.WORKER])
def test_parse_reads_labels_in_any_case(value) -> None:
    assert Role.parse(value) is Role.WORKER


def test_labels_are_the_lower_case_names() -> None:
    assert [r.label for r in Role] == ["worker", "collector"]
    assert all(Role.parse(r.label) is r for r in Role)


@pytest.mark.parametrize("value", ["relay", "", 1, None])
def test_parse_rejects_anything_else(value) -> None:
    with pytest.raises(ValueError, match="expected one of \\['worker', 'collector'\\]"):
        Role.parse(value)
