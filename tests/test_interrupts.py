"""railval.interrupts: a signal during a cleanup is held until the cleanup is done."""

from __future__ import annotations

import signal

import pytest

from railval.interrupts import Interrupted, Terminated, interrupt, uninterrupted


def test_a_signal_outside_a_cleanup_is_raised_at_once() -> None:
    with pytest.raises(KeyboardInterrupt) as caught:
        interrupt(signal.SIGINT)
    # a subclass: CPython's "unhandled KeyboardInterrupt" mark is for that exact type
    assert type(caught.value) is Interrupted
    with pytest.raises(Terminated):
        interrupt(signal.SIGTERM)


def test_a_signal_during_a_cleanup_is_raised_when_the_outermost_one_is_done() -> None:
    done: list[str] = []
    with pytest.raises(Terminated):
        with uninterrupted():
            with uninterrupted():
                interrupt(signal.SIGTERM)  # what the CLI's handler does on SIGTERM
                done.append("inner rest")
            done.append("outer rest")
        done.append("never")
    assert done == ["inner rest", "outer rest"]
    # held signals do not leak into the next cleanup
    with uninterrupted():
        done.append("next")
    assert done[-1] == "next"


def test_the_held_signal_wins_over_an_exception_leaving_the_cleanup() -> None:
    with pytest.raises(KeyboardInterrupt) as caught:
        with uninterrupted():
            interrupt(signal.SIGINT)
            raise ValueError("the cleanup's own failure")
    assert isinstance(caught.value.__context__, ValueError)
