"""Ctrl-C while the local pool waits on futures: noted, raised between waits, never inside."""

from __future__ import annotations

import signal
import time

import pytest

from pushsafe.sweep.schedulers import _interrupt_between_waits


@pytest.mark.skipif(not hasattr(signal, "SIGINT"), reason="needs SIGINT")
def test_a_ctrl_c_while_waiting_is_noted_and_the_handler_restored():
    # Python's own Ctrl-C handler, whatever this process inherited (a background job of a
    # shell starts with SIGINT ignored, and then no KeyboardInterrupt could come)
    inherited = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        _noted_and_restored()
    finally:
        signal.signal(signal.SIGINT, inherited)


def _noted_and_restored():
    before = signal.getsignal(signal.SIGINT)
    with _interrupt_between_waits() as asked:
        assert not asked()
        signal.raise_signal(signal.SIGINT)  # no KeyboardInterrupt here (inside a wait)
        assert asked()
    assert signal.getsignal(signal.SIGINT) is before
    with pytest.raises(KeyboardInterrupt):  # outside, Ctrl-C is a KeyboardInterrupt again
        signal.raise_signal(signal.SIGINT)
        time.sleep(2)  # the handler runs at once; the sleep is cut short
