"""The work behind ``mascot codegen``: generate, optionally build, run the example and validate.

:func:`run_codegen` writes the C project (:func:`mascot.simulate.compiled.project.generate_project`)
into the output folder (new or empty unless ``force``); with ``build`` it runs
``make all shared``, runs ``./mascot_example``, compares the compiled controllers with
CasADi on ``samples`` random inputs each and the compiled closed loop with the CasADi
RK4 backend (:mod:`mascot.deploy.validation`), over ``validation_horizon`` seconds
(default :data:`~mascot.deploy.validation.DEFAULT_HORIZON`, or the design's horizon if
shorter; ``None`` with ``full=True``: the design's whole horizon). With ``target``
(``--target cortex-m4f|cortex-m3``) it also writes the test image folder ``target/``
(:mod:`mascot.deploy.targets.boards`) and, with ``build``, builds it, runs it in QEMU and
compares with the host build (:mod:`mascot.deploy.targets.qemu_run`). With ``fmu``
(``--fmu``) it also writes the FMI 2.0 co-simulation FMUs' folders under ``fmu/``
(:mod:`mascot.deploy.fmu.writer`: the closed loop, one controller per agent) and, with
``build``, compiles and zips them into ``<name>_closed_loop.fmu`` /
``<name>_controller_<i>.fmu`` and checks them with FMPy (:mod:`mascot.deploy.fmu.check`:
``fmpy.validate_fmu`` on each, the closed-loop FMU against the compiled simulator); FMPy
missing is a one-line usage error, a design with ``[[faults]]`` a design error (key
``faults``). Returns the summary ``--json`` prints and the exit code: 0, or 1 when a
validation figure exceeds its tolerance or the example fails.
"""

from __future__ import annotations

from pathlib import Path

from mascot.kernel.errors import UsageError
from mascot.design.values import as_option_number

__all__ = ["run_codegen", "print_codegen", "target_lines", "fmu_lines"]


def run_codegen(design_path, out: Path, *, build: bool, force: bool, real: str = "double", variant: str | None = None,
                observer: bool = True, network: bool = True, validation_horizon: float | None = None,
                full: bool = False, samples: int = 1000, target: str | None = None,
                fmu: bool = False) -> tuple[dict, int]:
    """Run ``mascot codegen``; return (summary, exit code). See the module docstring."""
    from mascot.simulate.compiled.project import generate_project
    from mascot.deploy.validation import DEFAULT_HORIZON, validate_project
    from mascot.kernel.files import check_writable
    from mascot.design.loader import load_design

    if validation_horizon is not None:  # finite, 1e-12 ... 1e12 (docs/limits.md)
        as_option_number(validation_horizon, "--validation-horizon", positive=True)
    if samples < 1:
        raise UsageError(f"must be >= 1, found {samples}", option="--samples")
    tgt = None
    if target is not None:
        from mascot.deploy.targets.boards import get_target

        tgt = get_target(target)
    if fmu:
        from mascot.deploy.fmu.writer import check_platform, fmi_headers

        fmi_headers()  # FMPy installed: before any work
        if build:
            check_platform()
    check_writable(out, option="-o", folder=True)
    design = load_design(design_path)
    if fmu:
        from mascot.deploy.fmu.writer import check_fmu_design

        check_fmu_design(design)
    horizon = None if full else (validation_horizon if validation_horizon is not None else DEFAULT_HORIZON)
    if build:
        from mascot.deploy.validation import check_validation

        check_validation(design, horizon, option="--full-validation" if full else "--validation-horizon"
                         if validation_horizon is not None else None)
    gen = generate_project(design, Path(out), variant=variant, observer=observer, network=network, real=real,
                           force=force)
    spec = gen.spec
    summary = {
        "design": design.name, "out": str(out), "real": real, "files": list(gen.files), "prefix": spec.prefix,
        "hash": gen.manifest["hash"], "variant": variant, "observer": observer, "network": network,
        "controllers": gen.manifest["controllers"], "built": False, "target": None, "fmu": None,
    }
    if tgt is not None:
        from mascot.deploy.targets.image import write_target

        summary["files"] += write_target(gen, tgt)
        summary["target"] = {"target": tgt.name, "machine": tgt.machine, "built": False}
    if fmu:
        from mascot.deploy.fmu.writer import write_fmus

        written = write_fmus(gen, design)
        summary["files"] += written.pop("files")
        summary["fmu"] = written
    if not build:
        return summary, 0
    summary.update(validate_project(design, Path(out), gen, horizon, samples, variant, observer, network))
    summary["simulation"]["horizon_kind"] = ("full" if full else "default" if validation_horizon is None
                                             else "requested")
    ok = summary["example"]["ok"] and summary["controller"]["max"] <= (
        summary["controller"]["tolerance"] or float("inf")) and summary["simulation"]["passed"]
    if tgt is not None:
        from mascot.deploy.targets.qemu_run import run_target

        summary["target"] = {**run_target(gen, tgt), "built": True}
        ok = ok and summary["target"]["passed"]
    if fmu:
        from mascot.deploy.fmu.writer import build_fmus
        from mascot.deploy.fmu.check import check_fmus

        summary["fmu"] = build_fmus(Path(out), summary["fmu"], force=force)
        summary["files"] += [e["file"] for e in summary["fmu"]["fmus"]]
        summary["fmu"]["validation"] = check_fmus(design, summary["fmu"], Path(out), horizon, gen)
        ok = ok and summary["fmu"]["validation"]["passed"]
    return summary, 0 if ok else 1


def print_codegen(summary: dict, console=None) -> None:
    """Print the summary of ``mascot codegen``."""
    from rich.console import Console
    from rich.markup import escape

    from mascot.design.values import agent_ranges
    from mascot.reports.codegen_section import codegen_text

    con = console or Console()
    con.print(f"[bold]{escape(summary['design'])}[/bold]: wrote {len(summary['files'])} files to {summary['out']} "
              f"(prefix {summary['prefix']}, casadi_real {summary['real']})")
    for c in summary["controllers"]:
        u = c["update"]
        con.print(f"  controller {c['index']}: agents {agent_ranges(c['agents'])}"
                  f"{' (pinned)' if c['pinned'] else ''}, {c['nxi']} internal states; update step error "
                  f"{u['accuracy']:.3g} at h = {u['h']:g} s")
    if not summary["built"]:
        con.print("build with: make -C " + summary["out"] + "  (or mascot codegen --build)")
        if summary.get("fmu"):
            for line in fmu_lines(summary["fmu"]):
                con.print(line, highlight=False, markup=False)
        return
    ex = summary["example"]
    con.print(f"built; ./mascot_example {'ran' if ex['ok'] else 'FAILED (exit %d)' % ex['returncode']}"
              + (f": {ex['output'][0]}" if ex["output"] else ""), markup=False)
    for line in codegen_text(summary["controller"], summary["simulation"]):
        con.print(line, highlight=False, markup=False)
    if summary.get("target") and summary["target"].get("built"):
        for line in target_lines(summary["target"]):
            con.print(line, highlight=False, markup=False)
    if summary.get("fmu"):
        for line in fmu_lines(summary["fmu"]):
            con.print(line, highlight=False, markup=False)


def fmu_lines(f: dict) -> list[str]:
    """The lines ``mascot codegen --fmu`` prints about the FMUs (with ``--build``: FMPy's two figures)."""
    built = all(e["built"] for e in f["fmus"])
    names = ", ".join(e["file"] for e in f["fmus"])
    if not built:
        lines = [f"FMI 2.0 co-simulation FMU folders (modelDescription.xml, sources/) in {f['folder']} for {names}: "
                 f"compile and zip with mascot codegen --fmu --build (or make -C {f['folder']}, then zip each folder)"]
    else:
        lines = [f"FMI 2.0 co-simulation FMUs (binaries/linux64): {names}"]
    if f.get("skipped"):
        lines.append("  " + f["skipped"])
    v = f.get("validation")
    if v:
        bad = {k: p for k, p in v["problems"].items() if p}
        lines.append("  fmpy.validate_fmu: " + ("no problems in " + str(len(v["problems"])) + " FMUs" if not bad else
                                               "PROBLEMS: " + "; ".join(f"{k}: {p[0]}" for k, p in bad.items())))
        c = v["closed_loop"]
        what = (f"fmpy.simulate_fmu of the closed-loop FMU (rk4, step {c['step']:g} s, output every "
                f"{c['output_step']:g} s) vs the compiled simulator over {c['compared_until']:g} s")
        if c["error"]:
            lines.append(f"  {what}: FAILED ({c['error']})")
        else:
            lines.append(f"  {what}: max relative deviation of y, u, z1 {c['max_rel_deviation']:.3g} over "
                         f"{c['samples']} samples, {'within' if c['passed'] else 'ABOVE'} the tolerance "
                         f"{c['tolerance']:g}")
    return lines


def target_lines(t: dict) -> list[str]:
    """The lines ``mascot codegen --build --target`` prints about the target image."""
    lines = [f"target {t['target']} ({t['fpu']}), qemu-system-arm -machine {t['machine']}: image ran in "
             f"{t['qemu_s']:.2f} s; casadi_real {t['real']}; target vs host build of the same precision: max "
             f"{t['max_target_vs_host']:.3g} relative ({'bit-identical' if t['bit_identical'] else 'not bit-identical'}; "
             f"tolerance {t['tolerance']:.3g}): {'PASSED' if t['passed'] else 'FAILED'}"]
    for r in t["controllers"]:
        insns = (f"{r['instructions']:.0f} instructions per update (qemu -icount shift=0, SysTick)"
                 if r["instructions"] is not None else "instructions not counted")
        lines.append(f"  controller {r['controller']}: {r['steps']} updates, vs host {r['target_vs_host']:.3g}, "
                     f"vs CasADi (double) {r['vs_casadi']:.3g}; flash {r['flash']} B (mascot_ctrl{r['controller']}.o), "
                     f"RAM {r['static_ram']} B static + {r['agent_ram']} B per agent (xi, work); stack "
                     f"{r['stack_measured']} B measured, {r['stack_static']} B static (-fstack-usage); {insns}; "
                     f"software-double helpers: {', '.join(r['double_helpers']) or 'none'}")
    a = t["agent_object"]
    lines.append(f"  mascot_agent.o (wrappers, agents table): flash {a['text']} B, RAM {a['data'] + a['bss']} B; "
                 f"test image: {t['image']['text']} B text")
    return lines
