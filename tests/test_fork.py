"""The forked second core of `footplace reproduce` (footplace._fork): a result never depends on the child."""

from __future__ import annotations

import os
import time

import numpy as np
import pytest

from footplace import _fork

pytestmark = pytest.mark.skipif(not _fork._forkable(), reason="needs os.fork and two cores")


def test_the_work_runs_in_a_child_and_its_value_comes_back():
    parent = os.getpid()
    forked = _fork.start(lambda: (os.getpid(), np.arange(5.0) ** 2))
    pid, value = forked.result()
    assert pid != parent
    np.testing.assert_array_equal(value, [0.0, 1.0, 4.0, 9.0, 16.0])


def test_a_child_that_fails_has_its_work_re_done_here():
    parent = os.getpid()

    def work():
        if os.getpid() != parent:
            raise RuntimeError("the child fails")
        return "done here"

    assert _fork.start(work).result() == "done here"


def test_an_error_of_the_work_itself_surfaces_here_with_its_type():
    def work():
        raise ValueError("bad input")

    forked = _fork.start(work)
    with pytest.raises(ValueError, match="bad input"):
        forked.result()


def test_a_value_that_cannot_be_pickled_is_computed_here():
    parent = os.getpid()
    pid, function = _fork.start(lambda: (os.getpid(), lambda: 1)).result()  # a lambda does not pickle
    assert pid == parent and function() == 1


def test_cancel_stops_and_reaps_a_running_child():
    forked = _fork.start(lambda: time.sleep(60))
    pid = forked._pid
    start = time.monotonic()
    forked.cancel()
    assert time.monotonic() - start < 5
    with pytest.raises(ChildProcessError):
        os.waitpid(pid, os.WNOHANG)  # already reaped: no zombie left


def test_without_fork_the_work_runs_here_when_the_result_is_asked(monkeypatch):
    monkeypatch.setattr(_fork, "_forkable", lambda: False)
    calls = []
    forked = _fork.start(lambda: calls.append(os.getpid()) or 7)
    assert calls == []
    assert forked.result() == 7 and calls == [os.getpid()]


def test_alongside_gives_both_values_and_an_own_error_stops_the_child(monkeypatch):
    parent = os.getpid()
    child, own = _fork.alongside(lambda: os.getpid(), lambda: os.getpid())
    assert child != parent and own == parent
    cancelled = []
    original = _fork.Forked.cancel
    monkeypatch.setattr(_fork.Forked, "cancel", lambda self: cancelled.append(self._pid) or original(self))

    def fails():
        raise KeyError("own work")

    with pytest.raises(KeyError, match="own work"):
        _fork.alongside(lambda: time.sleep(60), fails)
    assert cancelled and cancelled[0] is not None  # the running child was stopped
