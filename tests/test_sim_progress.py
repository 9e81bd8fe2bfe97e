"""The terminal progress line of long runs (netpocket_sim.progress): its figures, and quiet
unless the stream is a terminal."""

from __future__ import annotations

import io

from netpocket_sim.progress import TerminalProgress


class Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_the_line_holds_simulated_time_wall_time_and_the_time_left_at_the_mean_rate():
    p = TerminalProgress(io.StringIO(), "escape")
    # a quarter of 0..20 s in 30 s of wall time: 90 s left at that rate
    assert p.line(5.0, 0.0, 20.0, 30.0) == "escape: t = 5.00 of 20 s (25 %), wall 30 s, about 90 s left"
    # a run started at 10 s: the fraction counts from there
    assert "(50 %)" in p.line(15.0, 10.0, 20.0, 8.0) and "about 8 s left" in p.line(15.0, 10.0, 20.0, 8.0)
    assert "time left unknown" in p.line(0.0, 0.0, 20.0, 1.0)


def test_only_a_terminal_gets_a_progress_line():
    assert TerminalProgress.for_terminal("x", io.StringIO()) is None
    tty = Tty()
    p = TerminalProgress.for_terminal("x", tty)
    assert p is not None
    p.interval = 0.0
    p(1.0, 0.0, 2.0)
    p(2.0, 0.0, 2.0)
    text = tty.getvalue()
    # rewritten in place (carriage returns), ended with a newline at the stop time
    assert text.count("\r") == 2 and text.endswith("\n") and "t = 2.00 of 2 s (100 %)" in text
    # a finished line needs no closing: close() adds nothing; a line left open is ended once
    p.close()
    assert tty.getvalue() == text
    p(1.0, 0.0, 2.0)
    p.close()
    p.close()
    assert tty.getvalue().endswith("(50 %), wall 0 s, about 0 s left\n") and tty.getvalue().count("\n") == 2


def test_updates_are_throttled_but_the_last_one_is_shown():
    tty = Tty()
    p = TerminalProgress(tty, interval=60.0)
    for k in range(1, 101):
        p(0.2 * k, 0.0, 20.0)
    lines = tty.getvalue().split("\r")[1:]
    assert len(lines) == 2 and "t = 20.00" in lines[-1]
