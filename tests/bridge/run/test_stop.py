"""bridge.run.stop: SIGINT / SIGTERM set the runners' stop flag instead of killing them."""

import os
import signal

import pytest

from bridge.run.stop import EXIT_INTERRUPTED, StopFlag, stop_on_signals


@pytest.mark.parametrize(
    ("signum", "name"), [(signal.SIGTERM, "SIGTERM"), (signal.SIGINT, "Ctrl-C (SIGINT)")]
)
def test_a_signal_sets_the_flag_and_the_handlers_are_put_back(signum, name):
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    flag = StopFlag()
    with stop_on_signals(flag):
        assert not flag and flag.name == ""
        os.kill(os.getpid(), signum)  # (Python runs the handler before the next line)
        assert flag and flag.signal == signum and flag.name == name
        os.kill(os.getpid(), signal.SIGTERM)  # a second SIGTERM changes nothing
        assert flag.signal == signum
    assert {s: signal.getsignal(s) for s in before} == before


@pytest.mark.parametrize("first", [signal.SIGINT, signal.SIGTERM])
def test_a_sigint_after_the_first_signal_interrupts_at_once(first):
    flag = StopFlag()
    with stop_on_signals(flag), pytest.raises(KeyboardInterrupt):
        os.kill(os.getpid(), first)
        os.kill(os.getpid(), signal.SIGINT)
    assert flag.signal == first


def test_interrupted_is_the_shells_status_for_ctrl_c():
    assert EXIT_INTERRUPTED == 130
