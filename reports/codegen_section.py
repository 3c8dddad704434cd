"""The report's "Generated code" section: the two validation figures of the generated C.

:func:`codegen_text` words the figures (also printed by ``mascot codegen --build``);
:func:`report_section` builds the design's code (cached), validates it and returns the
section's text; :func:`cached_report_section` takes that result from mascot's result cache when
the same design text was validated with the same tool and build before (issue 32: the main job
recomputes nothing it knows; for the 1000-agent ring the validation takes about 20 s).
"""

from __future__ import annotations

__all__ = ["codegen_text", "report_section", "cached_report_section"]


def _g(x) -> str:
    return "inf" if x == float("inf") else f"{x:.3g}"


def codegen_text(ctrl: dict, sim: dict) -> list[str]:
    """The two validation figures as sentences (the command's output and the report's section)."""
    from mascot.design.values import agent_ranges

    def who(agents) -> str:
        return f"agent{'s' if len(agents) > 1 else ''} {agent_ranges(agents)}"

    per = ", ".join(f"controller {r['controller']} ({who(r['agents'])}): {_g(r['max'])}" for r in ctrl["controllers"])
    if ctrl["real"] == "double":
        verdict = "within" if ctrl["passed"] else "ABOVE"
        first = (f"Compiled controller vs the CasADi Function on {ctrl['samples']} random inputs per controller "
                 f"(`u`, `dxi`, `xi0` and one update step): max |C - CasADi| / max(1, |CasADi|) = {_g(ctrl['max'])}, "
                 f"{verdict} the tolerance {ctrl['tolerance']:g} ({per}).")
    else:
        first = (f"Float build (casadi_real = float) vs the double CasADi Function on {ctrl['samples']} random "
                 f"inputs per controller: max |C - CasADi| / max(1, |CasADi|) = {_g(ctrl['max'])} ({per}).")
    kind = {"default": "the default validation horizon",
            "work": "shortened so that the CasADi reference run stays within 5e7 steps × states"}.get(
        sim.get("horizon_kind", "default"), "as requested")
    span = (f"the design's full horizon {sim['horizon']:g} s" if sim["is_full"] else
            f"a {sim['horizon']:g} s horizon ({kind}; the design's is "
            f"{sim['full_horizon']:g} s: `mascot codegen --build --full-validation` runs it)")
    div = (f"; the loop diverges at t = {sim['diverged_at']:g} s in both backends"
           + ("" if sim["same_divergence"] else " (NOT at the same sample)")
           + f", so samples up to {sim['compared_until']:g} s are compared") if sim["diverged"] else ""
    second = (f"Compiled closed-loop simulation vs the CasADi RK4 backend, same step {sim['step']:g} s, over {span}"
              f"{div}: max relative deviation {_g(sim['max_rel_deviation'])} over {sim['samples']} samples, "
              f"{'within' if sim['passed'] else 'ABOVE'} the tolerance {sim['tolerance']:g} "
              f"(wall time {sim['wall_c']:.3g} s C vs {sim['wall_python']:.3g} s CasADi).")
    return [first, second]



def report_section(design) -> dict:
    """The report's "Generated code" section: ``{"text": ...}`` with both validation figures.

    Builds (cached) the design's generated code with its own variant and the observer,
    validates it on the default horizon (shorter for large loops: :func:`~mascot.deploy.validation.report_horizon`,
    the text gives the horizon compared); without a C compiler the text says so.
    """
    from mascot.simulate.compiled.build_cache import cached_build
    from mascot.codegen.toolchain import have_compiler
    from mascot.codegen.project_spec import network_spec
    from mascot.deploy.validation import DEFAULT_HORIZON, report_horizon, validate_controllers, validate_simulation
    from mascot.simulate.trajectory import json_safe

    if not have_compiler():
        return {"text": "No C compiler (cc, gcc, clang or $CC) and make were found, so the generated code was "
                        "neither compiled nor validated."}
    project = cached_build(design)
    spec = network_spec(design)
    ctrl = validate_controllers(project, spec, "double", 1000, design.simulation.step)
    horizon = report_horizon(design)
    sim = validate_simulation(design, project=project, horizon=horizon)
    if horizon < min(DEFAULT_HORIZON, design.simulation.t_final):
        sim["horizon_kind"] = "work"
    k = len(spec.controllers)
    head = (f"`mascot codegen` generates {k} distinct controller{'s' if k > 1 else ''} for the {spec.N} agents "
            f"(C prefix `{spec.prefix}`; one discrete update is one RK4 step of the internal states with the "
            f"measurements held).")
    return json_safe({"text": " ".join([head, *codegen_text(ctrl, sim)]), "controller_max": ctrl["max"],
                      "simulation_max": sim["max_rel_deviation"]})


def cached_report_section(design) -> dict:
    """:func:`report_section`, from :func:`mascot.kernel.result_cache.cached_result` when it was computed before.

    The key is the design's text, the tool (:func:`~mascot.kernel.result_cache.tool_fingerprint`)
    and the build the validation ran (its folder's name: the generated structure, the compiler
    and its flags). A section taken from the cache says so in its text, since its wall times
    are those of the run that computed it; ``MASCOT_NO_CACHE=1`` computes it again.
    """
    import hashlib

    from mascot.codegen.toolchain import have_compiler
    from mascot.kernel.result_cache import cached_result
    from mascot.simulate.compiled.build_cache import cached_build

    if not have_compiler():
        return report_section(design)
    build = cached_build(design).name  # cached: the same folder report_section validates
    fresh: list[bool] = []

    def compute() -> dict:
        fresh.append(True)
        return report_section(design)

    key = hashlib.sha256(f"{design.text_sha256}\n{build}".encode()).hexdigest()
    section = cached_result("report-codegen", key, compute)
    if not fresh:
        section["text"] += (" These figures were computed by an earlier report of the same design text with the same "
                            "tool and build, and are taken from mascot's result cache (`MASCOT_NO_CACHE=1` computes "
                            "them again).")
    return section
