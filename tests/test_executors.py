"""Executors run every task once and report failures per task."""

from __future__ import annotations

import pytest

from sadrl.errors import InvalidParameterError
from sadrl.executors import LocalExecutor, SerialExecutor, make_executor


def square_or_fail(x: int) -> int:
    if x == 3:
        raise ValueError("three is not allowed")
    return x * x


@pytest.mark.parametrize("executor", [SerialExecutor(), LocalExecutor(2)])
def test_every_item_once_with_errors_reported(executor):
    results = dict(executor.map_unordered(square_or_fail, range(5)))
    assert sorted(results) == [0, 1, 2, 3, 4]
    assert {k: v.result for k, v in results.items() if v.ok} == {0: 0, 1: 1, 2: 4, 4: 16}
    assert not results[3].ok and "three is not allowed" in results[3].error


def test_make_executor():
    assert isinstance(make_executor(1), SerialExecutor)
    assert isinstance(make_executor(2), LocalExecutor)
    with pytest.raises(InvalidParameterError):
        LocalExecutor(-1)
