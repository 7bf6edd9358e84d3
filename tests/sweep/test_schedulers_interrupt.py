"""Ctrl-C while the local pool waits on futures: noted, raised between waits, never inside."""

from __future__ import annotations

import signal
import time

import pytest

from pushsafe.sweep.schedulers import _interrupt_between_waits


@pytest.mark.skipif(not hasattr(signal, "SIGINT"), reason="needs SIGINT")
def test_a_ctrl_c_while_waiting_is_noted_and_the_handler_restored():
    before = signal.getsignal(signal.SIGINT)
    with _interrupt_between_waits() as asked:
        assert not asked()
        # raise_signal: to this (the main) thread; os.kill may land on another of the process's
        # threads, which leaves the main thread's sleep running (a flaky DID NOT RAISE in CI)
        signal.raise_signal(signal.SIGINT)  # no KeyboardInterrupt here (inside a wait)
        assert asked()
    assert signal.getsignal(signal.SIGINT) is before
    with pytest.raises(KeyboardInterrupt):  # outside, Ctrl-C is a KeyboardInterrupt again
        signal.raise_signal(signal.SIGINT)
        time.sleep(2)  # the handler runs at once; the sleep is cut short
