"""What the IPOPT searches of ``mascot refute`` share: Ctrl-C kept through a solve, the starts, JSON numbers."""

from __future__ import annotations

import numpy as np

__all__ = ["Interrupts", "ipopt_starts", "finite"]


class Interrupts:
    """Ctrl-C during IPOPT, kept: CasADi turns the KeyboardInterrupt raised in its iteration
    callback into a warning and a finished (stopped) solve, so the interrupt would be lost and the
    search would go on. Inside this block a SIGINT still stops the solve (the handler raises, as
    Python's does) and is remembered; :meth:`check` raises it after the solver returns.
    """

    def __enter__(self):
        import signal
        import threading

        self.hit, self._previous = False, None
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._handler)
        return self

    def _handler(self, signum, frame):
        self.hit = True
        raise KeyboardInterrupt

    def check(self) -> None:
        if self.hit:
            raise KeyboardInterrupt

    def __exit__(self, *exc):
        import signal

        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
        return False


def ipopt_starts(solver, gap, picks, cand_t, cand_w, lbx, ubx, interrupts: Interrupts, say) -> list:
    """IPOPT from each pick; (g, t, w) of every start that evaluates. A Ctrl-C ends the search (KeyboardInterrupt)."""
    found = []
    for n, k in enumerate(picks, 1):
        say(n)
        x0 = np.r_[cand_t[k], cand_w[k]]
        try:
            sol = solver(x0=x0, lbx=lbx, ubx=ubx)
        except RuntimeError:  # a start that fails to evaluate: keep the others
            interrupts.check()
            continue
        interrupts.check()  # CasADi ends a solve on Ctrl-C and returns: the interrupt is ours to raise
        xs = np.asarray(sol["x"]).ravel()
        gv = float(gap(xs[0], xs[1:])[0])
        if np.isfinite(gv):
            found.append((gv, float(xs[0]), xs[1:].copy()))
    return found


def finite(x) -> float | None:
    """A number for strict JSON: None for NaN, ±inf and None."""
    return None if x is None or not np.isfinite(float(x)) else float(x)
