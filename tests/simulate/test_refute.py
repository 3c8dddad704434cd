"""mascot refute: a state that breaks V̇ ≤ −κV + M (77), M taken at that state.

References: the paper example after ``mascot synth --gains`` (printed κ = 2; its rigorous
rate is negative, so the printed inequality cannot hold everywhere) must be refuted, and
the refuting state is re-evaluated here with an independent algorithm: V̇ and the time
derivatives inside M(t, w) by central finite differences along the closed loop's own
right-hand side, not CasADi's automatic differentiation that the search uses. A design
whose rigorous rate is positive and which is certified (y^d ≡ 0) is not refuted with the
same budget.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mascot.cli import main
from _paths import DESIGNS



def _cli(capsys, *args: str) -> tuple[int, str]:
    with pytest.raises(SystemExit) as exc:
        main(list(args))
    return int(exc.value.code or 0), capsys.readouterr().out


@pytest.fixture(scope="module")
def fixed(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("refute") / "fixed.toml"
    with pytest.raises(SystemExit) as exc:
        main(["synth", "--gains", "-o", str(out), "--json"])
    assert exc.value.code == 0
    return out


def _independent_g(design, kappa: float, t: float, w: np.ndarray) -> tuple[float, float, float, float]:
    """g = V̇ + κV − M(t, w) with every time derivative by central differences along rhs (step h)."""
    from mascot.symbolic.closed_loop import build_closed_loop
    from mascot.symbolic.lyapunov import lyapunov_terms
    from mascot.verify.check import check_design

    rep = check_design(design)
    P = {(o.agent, o.subsystem): o.check.P for o in rep.observers if o.check.P is not None}
    loop = build_closed_loop(design, None, observer=True, network=True)
    lyap = lyapunov_terms(design, loop, P=P)
    f = np.asarray(loop.rhs(t, w)).ravel()

    def along(fun, h):  # d/dt of fun(t, w) along the flow, central difference
        return (fun(t + h, w + h * f) - fun(t - h, w - h * f)) / (2 * h)

    def V(tt, ww):
        return float(lyap.terms(tt, ww)[5])

    h = 1e-7 / max(1.0, float(np.linalg.norm(f)) / max(1.0, float(np.linalg.norm(w))))
    Vdot = along(V, h)
    M = 0.0
    for agent, lay in zip(design.agents, loop.layout):
        for q, sl in lay.alpha_bar.items():
            U = np.atleast_2d(agent.Upsilon[q - 1])

            def alpha(tt, ww, sl=sl, U=U):  # α = ᾱ + Υᾱ̇ (19), (65)
                return ww[sl] + U @ np.asarray(loop.rhs(tt, ww)).ravel()[sl]
            M += 0.5 * float(np.sum(along(alpha, h) ** 2))
    off = 0
    for i, q in lyap.blocks:
        agent = design.agents[i - 1]
        m, r = design.system.dim, agent.observer.order

        def last(tt, ww, off=off, m=m, r=r):
            return np.asarray(lyap.disturbance(tt, ww)[0]).ravel()[off + (r - 1) * m: off + r * m]
        M += float(agent.analysis.a[q]) * float(np.sum(along(last, h) ** 2))
        off += m * r
    for fit in lyap.fits:
        agent = design.agents[fit.agent - 1]
        M += agent.network.leakage[fit.subsystem] * agent.analysis.pi[fit.subsystem] / 2 * float(np.sum(fit.W ** 2))
    v = V(t, w)
    return Vdot + kappa * v - M, v, Vdot, M


@pytest.mark.slow
def test_the_printed_rate_of_the_synthesised_paper_design_is_refuted_and_confirmed(fixed, capsys):
    from mascot.design.loader import load_design

    code, out = _cli(capsys, "refute", str(fixed), "--rate", "printed", "--json")
    doc = json.loads(out)
    r = doc["rates"]["printed"]
    assert code == 1 and doc["refuted"] and r["refuted"] and r["kappa"] == pytest.approx(2.0, rel=1e-6)
    assert r["trajectory_confirms"] is True
    assert {"g", "t", "state", "errors", "V", "Vdot", "M", "kappa", "trajectory_confirms"} <= r.keys()
    g, V, Vdot, M = _independent_g(load_design(fixed), r["kappa"], r["t"], np.asarray(r["state"]))
    assert g > 0
    assert V == pytest.approx(r["V"], rel=1e-9)
    assert Vdot == pytest.approx(r["Vdot"], rel=1e-4) and M == pytest.approx(r["M"], rel=1e-4)
    assert g == pytest.approx(r["g"], rel=1e-3)


@pytest.mark.slow
def test_a_design_with_a_sound_rate_is_not_refuted_with_the_same_budget(capsys, tmp_path):
    """feasible_scalar with y^d ≡ 0: rigorous rate 3, nothing unbounded (test_verdicts); neither rate is refuted."""
    p = tmp_path / "regulate.toml"
    p.write_text((DESIGNS / "feasible_scalar.toml").read_text().replace('output = ["0.5*sin(t)"]', 'output = ["0"]'))
    code, out = _cli(capsys, "check", str(p), "--json")
    assert code == 1 and json.loads(out)["verdict"] == "rate-only"  # the rate is sound; no region (test_region.py)
    code, out = _cli(capsys, "refute", str(p), "--json")
    doc = _strict(out)
    assert code == 0 and not doc["refuted"] and doc["status"] == "not refuted"
    for r in doc["rates"].values():
        assert not r["refuted"] and r["trajectory_confirms"] is None
        assert r["note"].startswith("no counterexample found in the box R = 1e+06 with 512 samples")


def _strict(text: str) -> dict:
    """json.loads that refuses NaN and ±Infinity (Python's own json accepts them; strict parsers do not)."""
    def bad(token):
        raise ValueError(f"not strict JSON: {token}")

    return json.loads(text, parse_constant=bad)


@pytest.mark.slow
def test_the_leakage_ray_refutes_a_printed_rate_its_leakage_cannot_carry(capsys, tmp_path):
    """Issue 26: feasible_scalar with Γ = 1000 on q = 1 (λ = 4): printed κ = 0.49975 (observer-bound), but along
    W̃ ⊥ Φ the controller and observer do not see W̃ and ½|W̃|² decays at 2λ/Γ = 0.008 ≪ κ. By hand at
    W̃ = s d, |d| = 1: V̇ + κV − M ≈ (κ − 0.008) s²/2 − M, positive for s of order R = 1e6. The default budget
    refutes the printed rate (and not the rigorous one, 2λ(1/Γ − 1/(4Γ)) = 0.006 < 0.008)."""
    p = tmp_path / "leak.toml"
    text = (DESIGNS / "feasible_scalar.toml").read_text()
    assert "learning_gain = 2.0" in text
    p.write_text(text.replace("learning_gain = 2.0", "learning_gain = 1000.0"))
    code, out = _cli(capsys, "refute", str(p), "--json")
    doc = _strict(out)
    assert code == 1 and doc["status"] == "refuted"
    assert doc["rates"]["printed"]["status"] == "refuted" and doc["rates"]["printed"]["kappa"] == pytest.approx(0.49975)
    assert doc["rates"]["rigorous"]["status"] == "not refuted"
    assert doc["rates"]["rigorous"]["kappa"] == pytest.approx(2 * 4 * (1 / 1000 - 1 / 4000))
    # the ray start alone: W̃ ⊥ Φ at the state, and g > 0 there (the gap Function of the search)
    from mascot.design.loader import load_design
    from mascot.simulate.refute import _ray_starts, gap_function
    from mascot.simulate.simulation import simulate
    from mascot.symbolic.closed_loop import build_closed_loop
    from mascot.symbolic.lyapunov import lyapunov_terms
    from mascot.verify.check import check_design

    design = load_design(p)
    rep = check_design(design)
    P = {(o.agent, o.subsystem): o.check.P for o in rep.observers}
    loop = build_closed_loop(design, None)
    lyap = lyapunov_terms(design, loop, P=P)
    traj = simulate(loop, 0.1, 1e-3, output_step=1e-2)
    ts, ws = _ray_starts(design, loop, lyap, P, traj, 1e6, np.random.default_rng(0))
    gap = gap_function(design, loop, lyap, rep.kappa, rigorous=False)
    g = np.asarray(gap.map(ts.size)(ts[None, :], ws.T)[0]).ravel()
    assert np.nanmax(g) > 1e9


@pytest.mark.slow
def test_nothing_to_attack_has_its_own_status_and_exit_code(capsys):
    """The paper example: both rates ≤ 0 (check: −1399 and −2799.8), so (77) claims no decay: exit 6, not 0."""
    code, out = _cli(capsys, "refute", "--json")
    doc = _strict(out)
    assert code == 6 and doc["status"] == "nothing to attack" and not doc["refuted"]
    assert {r["status"] for r in doc["rates"].values()} == {"nothing to attack"}
    assert all(r["g"] is None and r["V"] is None for r in doc["rates"].values())  # null, never NaN


@pytest.mark.subprocess
@pytest.mark.slow
def test_progress_reaches_stderr_with_json(tmp_path):
    """On a terminal (forced with TTY_COMPATIBLE=1) refute --json shows its phases on stderr, stdout stays JSON."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "TTY_COMPATIBLE": "1", "COLUMNS": "120"}
    r = subprocess.run([sys.executable, "-m", "mascot", "refute", "--json", "--samples", "8", "--starts", "1"],
                       capture_output=True, text=True, timeout=600, env=env)
    assert r.returncode == 6, r.stderr[-500:]
    _strict(r.stdout)
    assert "building V, V̇ and M(t, w)" in r.stderr and "trajectory" in r.stderr


@pytest.mark.parametrize("args, option", [(["--rate", "fast"], "--rate"), (["--box", "0"], "--box"),
                                          (["--box", "1e308"], "--box"), (["--seed", "-1"], "--seed"),
                                          (["--starts", "0"], "--starts"), (["--samples", "1000000"], "--samples")])
def test_bad_options(capsys, args, option):
    with pytest.raises(SystemExit) as exc:
        main(["refute", *args])
    err = capsys.readouterr().err  # one line naming the option (choices are checked by the command line itself)
    assert exc.value.code == 2 and err.startswith("error: ") and option in err and err.count("\n") == 1


@pytest.mark.slow
def test_the_rigorous_rate_of_the_rigorous_paper_design_is_not_refuted(capsys, rigorous_paper):
    """synth --gains --rigorous on the paper example (a sound rate ≈ 2, rate-only): the same budget finds nothing."""
    s, code, out = rigorous_paper
    assert code == 1 and s["check"]["feasible_rigorous"]  # a sound rate; no region (the verdict rate-only)
    code, text = _cli(capsys, "refute", str(out), "--rate", "rigorous", "--json")
    r = json.loads(text)["rates"]["rigorous"]
    assert code == 0 and not r["refuted"] and r["kappa"] == pytest.approx(s["check"]["kappa_rigorous"])
    assert r["g"] < 0  # the best state found still satisfies (77) with M taken there


@pytest.mark.subprocess
@pytest.mark.slow
def test_report_refute_puts_the_counterexample_on_page_1(tmp_path):
    """mascot report --refute: page 1 says which rate was refuted; the section shows V leaving the bound (78).
    On the leakage design of the test above (its printed rate is refuted; a report of about 10 s)."""
    import subprocess
    import sys
    import unicodedata

    from pypdf import PdfReader

    leak = tmp_path / "leak.toml"
    leak.write_text((DESIGNS / "feasible_scalar.toml").read_text().replace("learning_gain = 2.0",
                                                                           "learning_gain = 1000.0"))
    out = tmp_path / "r.pdf"
    r = subprocess.run([sys.executable, "-m", "mascot", "report", str(leak), "--refute", "--no-simulate", "-o",
                        str(out)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    pages = [unicodedata.normalize("NFKC", p.extract_text()) for p in PdfReader(out).pages]
    assert "refuted (printed)" in " ".join(pages[0].split())
    text = " ".join(" ".join(pages).split())
    assert "Counterexamples" in text and "REFUTED at t =" in text and "V from the state that refutes" in text


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(p.name for p in DESIGNS.glob("*.toml")))
def test_the_json_is_strict_on_every_test_design(capsys, name):
    code, out = _cli(capsys, "refute", str(DESIGNS / name), "--json", "--samples", "4", "--starts", "1")
    doc = _strict(out)
    assert code in (0, 1, 6) and doc["status"] in ("refuted", "not refuted", "nothing to attack")
    assert code == {"not refuted": 0, "refuted": 1, "nothing to attack": 6}[doc["status"]]


def test_the_region_self_test_finds_no_state_above_the_suprema(capsys):
    """refute --region on the hand-derived design: the search reaches every supremum (linear signals: the
    enclosure is exact, found/supremum = 1 to 1e-9) and exceeds none; JSON strict."""
    code, out = _cli(capsys, "refute", str(DESIGNS / "region_scalar.toml"), "--region", "--json", "--samples", "400",
                     "--starts", "2")
    doc = _strict(out)
    assert code == 0 and doc["status"] == "not refuted" and doc["verdict"] == "certified"
    t = doc["region_test"]
    assert t["level_kind"] == "p0" and not t["refuted"]
    for s in t["signals"]:
        assert not s["exceeded"] and s["ratio"] == pytest.approx(1.0, abs=1e-6), s


def test_a_ctrl_c_inside_ipopt_is_not_lost():
    """CasADi turns a KeyboardInterrupt raised in IPOPT's callback into a warning and a returned solve (issue 25:
    refute went on and exited 0). A stand-in solver does what CasADi does (catches the interrupt, returns); the
    search must raise it after that solve, and not start the next one."""
    import os
    import signal

    from mascot.simulate.ipopt_search import Interrupts as _Interrupts, ipopt_starts as _ipopt_starts

    calls = []

    def solver(**kwargs):
        calls.append(kwargs["x0"])
        try:
            os.kill(os.getpid(), signal.SIGINT)  # Ctrl-C while "IPOPT" runs
            for _ in range(10_000):  # Python runs the handler at its next check: here
                pass
        except KeyboardInterrupt:
            pass  # what CasADi's callback wrapper does
        return {"x": np.zeros(3)}

    gap = lambda t, w: [0.0]  # noqa: E731
    with pytest.raises(KeyboardInterrupt):
        with _Interrupts() as interrupts:
            _ipopt_starts(solver, gap, [0, 1, 2], np.zeros(3), np.zeros((3, 2)), None, None, interrupts, lambda n: None)
    assert len(calls) == 1
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # the handler is put back
