"""The work behind ``mascot codegen``: generate, optionally build, run the example and validate.

:func:`run_codegen` writes the C project (:func:`mascot.codegen.generate.generate_project`)
into the output folder (new or empty unless ``force``); with ``build`` it runs
``make all shared``, runs ``./mascot_example``, compares the compiled controllers with
CasADi on ``samples`` random inputs each and the compiled closed loop with the CasADi
RK4 backend (:mod:`mascot.codegen.validate`), over ``validation_horizon`` seconds
(default :data:`~mascot.codegen.validate.DEFAULT_HORIZON`, or the design's horizon if
shorter; ``None`` with ``full=True``: the design's whole horizon). Returns the summary
``--json`` prints and the exit code: 0, or 1 when a validation figure exceeds its
tolerance or the example fails.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

from .errors import DesignError

__all__ = ["run_codegen", "print_codegen", "codegen_text"]


def run_codegen(design_path, out: Path, *, build: bool, force: bool, real: str = "double", variant: str | None = None,
                observer: bool = True, network: bool = True, validation_horizon: float | None = None,
                full: bool = False, samples: int = 1000) -> tuple[dict, int]:
    """Run ``mascot codegen``; return (summary, exit code). See the module docstring."""
    from .codegen.generate import generate_project
    from .codegen.validate import DEFAULT_HORIZON
    from .loader import load_design

    if validation_horizon is not None and not validation_horizon > 0:
        raise DesignError(f"must be > 0, found {validation_horizon}", key="--validation-horizon")
    if samples < 1:
        raise DesignError(f"must be >= 1, found {samples}", key="--samples")
    design = load_design(design_path)
    gen = generate_project(design, Path(out), variant=variant, observer=observer, network=network, real=real,
                           force=force)
    spec = gen.spec
    summary = {
        "design": design.name, "out": str(out), "real": real, "files": list(gen.files), "prefix": spec.prefix,
        "hash": gen.manifest["hash"], "variant": variant, "observer": observer, "network": network,
        "controllers": gen.manifest["controllers"], "built": False,
    }
    if not build:
        return summary, 0
    horizon = None if full else (validation_horizon if validation_horizon is not None else DEFAULT_HORIZON)
    summary.update(validate_built(design, Path(out), gen, horizon, samples, variant, observer, network))
    summary["simulation"]["horizon_kind"] = ("full" if full else "default" if validation_horizon is None
                                             else "requested")
    ok = summary["example"]["ok"] and summary["controller"]["max"] <= (
        summary["controller"]["tolerance"] or float("inf")) and summary["simulation"]["passed"]
    return summary, 0 if ok else 1


def validate_built(design, project: Path, gen, horizon: float | None, samples: int, variant, observer: bool,
                   network: bool) -> dict:
    """``make all shared`` in ``project``, run the example, validate controller and simulation."""
    from .codegen.build import make
    from .codegen.validate import validate_controllers, validate_simulation

    make(project, ("all", "shared"))
    p = subprocess.run([str(project / "mascot_example")], capture_output=True, text=True, timeout=120)
    example = {"ok": p.returncode == 0, "returncode": p.returncode, "output": p.stdout.strip().splitlines()[-1:]}
    ctrl = validate_controllers(project, gen.spec, gen.real, samples, design.simulation.step)
    sim = validate_simulation(design, horizon=horizon, variant=variant, observer=observer, network=network,
                              project=project)
    return {"built": True, "example": example, "controller": ctrl, "simulation": sim}


def _g(x) -> str:
    return "inf" if x == float("inf") else f"{x:.3g}"


def codegen_text(ctrl: dict, sim: dict) -> list[str]:
    """The two validation figures as sentences (the command's output and the report's section)."""
    per = ", ".join(f"controller {r['controller']} (agents {', '.join(map(str, r['agents']))}): {_g(r['max'])}"
                    for r in ctrl["controllers"])
    if ctrl["real"] == "double":
        verdict = "within" if ctrl["passed"] else "ABOVE"
        first = (f"Compiled controller vs the CasADi Function on {ctrl['samples']} random inputs per controller "
                 f"(u, dxi, xi0 and one update step): max |C - CasADi| / max(1, |CasADi|) = {_g(ctrl['max'])}, "
                 f"{verdict} the tolerance {ctrl['tolerance']:g} ({per}).")
    else:
        first = (f"Float build (casadi_real = float) vs the double CasADi Function on {ctrl['samples']} random "
                 f"inputs per controller: max |C - CasADi| / max(1, |CasADi|) = {_g(ctrl['max'])} ({per}).")
    kind = "the default validation horizon" if sim.get("horizon_kind", "default") == "default" else "as requested"
    span = (f"the design's full horizon {sim['horizon']:g} s" if sim["is_full"] else
            f"a {sim['horizon']:g} s horizon ({kind}; the design's is "
            f"{sim['full_horizon']:g} s: mascot codegen --build --full-validation runs it)")
    div = (f"; the loop diverges at t = {sim['diverged_at']:g} s in both backends"
           + ("" if sim["same_divergence"] else " (NOT at the same sample)")
           + f", so samples up to {sim['compared_until']:g} s are compared") if sim["diverged"] else ""
    second = (f"Compiled closed-loop simulation vs the CasADi RK4 backend, same step {sim['step']:g} s, over {span}"
              f"{div}: max relative deviation {_g(sim['max_rel_deviation'])} over {sim['samples']} samples, "
              f"{'within' if sim['passed'] else 'ABOVE'} the tolerance {sim['tolerance']:g} "
              f"(wall time {sim['wall_c']:.3g} s C vs {sim['wall_python']:.3g} s CasADi).")
    return [first, second]


def print_codegen(summary: dict, console=None) -> None:
    """Print the summary of ``mascot codegen``."""
    from rich.console import Console
    from rich.markup import escape

    con = console or Console()
    con.print(f"[bold]{escape(summary['design'])}[/bold]: wrote {len(summary['files'])} files to {summary['out']} "
              f"(prefix {summary['prefix']}, casadi_real {summary['real']})")
    for c in summary["controllers"]:
        u = c["update"]
        con.print(f"  controller {c['index']}: agents {', '.join(map(str, c['agents']))}"
                  f"{' (pinned)' if c['pinned'] else ''}, {c['nxi']} internal states; update step error "
                  f"{u['accuracy']:.3g} at h = {u['h']:g} s")
    if not summary["built"]:
        con.print("build with: make -C " + summary["out"] + "  (or mascot codegen --build)")
        return
    ex = summary["example"]
    con.print(f"built; ./mascot_example {'ran' if ex['ok'] else 'FAILED (exit %d)' % ex['returncode']}"
              + (f": {ex['output'][0]}" if ex["output"] else ""), markup=False)
    for line in codegen_text(summary["controller"], summary["simulation"]):
        con.print(line, highlight=False, markup=False)


def report_section(design) -> dict:
    """The report's "Generated code" section: ``{"text": ...}`` with both validation figures.

    Builds (cached) the design's generated code with its own variant and the observer,
    validates it on the default horizon; without a C compiler the text says so.
    """
    from .codegen.build import cached_build, have_compiler
    from .codegen.spec import network_spec
    from .codegen.validate import validate_controllers, validate_simulation

    if not have_compiler():
        return {"text": "No C compiler (cc, gcc, clang or $CC) and make were found, so the generated code was "
                        "neither compiled nor validated."}
    project = cached_build(design)
    spec = network_spec(design)
    ctrl = validate_controllers(project, spec, "double", 1000, design.simulation.step)
    sim = validate_simulation(design, project=project)
    head = (f"mascot codegen generates {len(spec.controllers)} distinct controller(s) for the {spec.N} agents "
            f"(C prefix {spec.prefix}; one discrete update = one RK4 step of the internal states with the "
            f"measurements held).")
    from .trajectory import json_safe

    return json_safe({"text": " ".join([head, *codegen_text(ctrl, sim)]), "controller_max": ctrl["max"],
                      "simulation_max": sim["max_rel_deviation"]})
