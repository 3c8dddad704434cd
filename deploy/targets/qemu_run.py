"""Building and running a target test image, and what ``--build --target`` reports.

:func:`run_target` runs ``make`` in the project's ``target/`` folder (:mod:`.image`),
runs ``test_host`` (the host build of the test program, the same precision) and the
image in ``qemu-system-arm -machine <board> -icount shift=0`` with semihosting, and
compares. Figures, per distinct controller:

- ``target_vs_host``: max over steps and components of |target - host| / max(1, max |host|)
  over ξ(0), u and ξ⁺ of every step, and whether every value is bit-identical;
- ``vs_casadi``: the same figure for the target against the double CasADi step
  Function on the same (rounded) sequence (:func:`.image.casadi_reference`);
- ``flash`` / ``ram``: ``arm-none-eabi-size`` of the controller's object
  ``mascot_ctrl<c>.o`` (text; data + bss: 0, the generated code writes no global), and
  the caller-owned memory of one agent: ξ, the work arrays (``SZ_W`` reals, ``SZ_IW``
  ints) in bytes; ``mascot_agent.o`` (wrappers of all controllers, agents table) is
  reported once;
- ``stack``: measured, the high-water mark of one ``_update`` call on the target
  (stack painted below the caller; resolution 64 bytes), and static, the sum of the
  ``-fstack-usage`` frames on the call chain ``_update`` -> ``_step`` -> the largest
  CasADi body;
- ``instructions``: instructions per ``_update``, counted with QEMU's ``-icount shift=0``
  (one instruction per virtual nanosecond) and the 25 MHz SysTick, calibrated in the
  image on a loop of exactly 200000 instructions; None (not counted) if SysTick did
  not advance. QEMU models no pipeline or memory timing: these are instructions, not cycles.
- ``double_helpers``: the ``__aeabi_d*`` (software double) symbols the controller
  objects reference (``arm-none-eabi-nm``; must be empty for a float Cortex-M4F build).

Tolerances (:data:`TARGET_TOL`): a float build may differ from its host build in the
last bits where newlib's and glibc's ``expf`` round differently; the tolerance is
``64 * FLT_EPSILON`` relative (double: ``64 * DBL_EPSILON``).
"""

from __future__ import annotations

import re
import time
from pathlib import Path

import numpy as np

from mascot.kernel.errors import BuildError
from mascot.kernel.files import refuse_links_below
from mascot.codegen.toolchain import run_tool as _run
from .image import casadi_reference
from .boards import TARGET_DIR, Target, missing_tools

__all__ = ["TARGET_TOL", "run_target", "parse_output", "CALIBRATION_INSNS"]

TARGET_TOL = {"float": 64 * float(np.finfo(np.float32).eps), "double": 64 * float(np.finfo(np.float64).eps)}
CALIBRATION_INSNS = 200000
_QEMU_TIMEOUT = 300.0


def parse_output(text: str, real: str) -> dict:
    """The values and figures printed by ``test_main.c``: ``{"xi0": {c: a}, "u": {c: (K, s)}, "xi": ..., ...}``."""
    dtype = ">f4" if real == "float" else ">f8"
    out: dict = {"xi0": {}, "u": {}, "xi": {}, "stack": {}, "ticks": {}, "calibration": None, "done": False}
    rows: dict = {"u": {}, "xi": {}}
    for line in text.splitlines():
        parts = line.split()
        if not parts:
            continue
        tag = parts[0]
        if tag in ("xi0", "u", "xi"):
            c, k = int(parts[1]), int(parts[2])
            vals = np.frombuffer(bytes.fromhex("".join(parts[3:])), dtype=dtype).astype(np.float64)
            if tag == "xi0":
                out["xi0"][c] = vals
            else:
                rows[tag].setdefault(c, {})[k] = vals
        elif tag == "stack":
            out["stack"][int(parts[1])] = int(parts[2])
        elif tag == "ticks":
            out["ticks"][int(parts[1])] = (int(parts[2]), int(parts[3]))
        elif tag == "calibration":
            out["calibration"] = int(parts[1])
        elif tag == "done":
            out["done"] = True
    for tag in ("u", "xi"):
        for c, by_k in rows[tag].items():
            out[tag][c] = np.array([by_k[k] for k in sorted(by_k)])
    return out


def _rel(a: np.ndarray, ref: np.ndarray) -> float:
    if ref.size == 0:
        return 0.0
    if a.shape != ref.shape or not np.all(np.isfinite(a)):
        return float("inf")
    ref2 = ref.reshape(ref.shape[0], -1) if ref.ndim > 1 else ref.reshape(1, -1)
    a2 = a.reshape(ref2.shape)
    scale = np.maximum(1.0, np.abs(ref2).max(axis=0, keepdims=True))
    return float((np.abs(a2 - ref2) / scale).max())


def _compare(a: dict, b: dict, c: int) -> tuple[float, bool]:
    errs, same = [], True
    for key in ("xi0", "u", "xi"):
        x, y = np.asarray(a[key][c]), np.asarray(b[key][c])
        errs.append(_rel(x, y))
        same = same and x.shape == y.shape and bool(np.array_equal(x, y))
    return max(errs), same


def _sizes(folder: Path, obj: str) -> dict:
    p = _run(["arm-none-eabi-size", "-B", obj], folder, 60, "arm-none-eabi-size")
    text, data, bss = (int(v) for v in p.stdout.strip().splitlines()[-1].split()[:3])
    return {"text": text, "data": data, "bss": bss}


def _stack_usage(folder: Path) -> dict[str, int]:
    frames: dict[str, int] = {}
    for su in sorted((folder / "build").glob("*.su")):
        for line in su.read_text().splitlines():
            m = re.match(r"^\S+:\d+:\d+:(\w+)\s+(\d+)\s+(\w+)", line)
            if m:
                frames[f"{su.stem}:{m.group(1)}"] = int(m.group(2))
    return frames


def _static_stack(frames: dict[str, int], stem: str, name: str) -> int:
    bodies = [v for k, v in frames.items() if k.startswith(f"{stem}:casadi_f")]
    return frames.get(f"mascot_agent:{name}_update", 0) + frames.get(f"{stem}:{name}_step", 0) + max(bodies or [0])


def _double_helpers(folder: Path, objs: list[str]) -> list[str]:
    p = _run(["arm-none-eabi-nm", *objs], folder, 60, "arm-none-eabi-nm")
    return sorted({ln.split()[-1] for ln in p.stdout.splitlines() if ln.strip().startswith("U ")
                   and ln.split()[-1].startswith("__aeabi_d")})


def run_target(gen, target: Target, jobs: int = 2) -> dict:
    """Build ``target/`` of the generated project ``gen``, run host and QEMU, compare (module docstring)."""
    refuse_links_below(Path(gen.out_dir), option="-o")  # right before make: target/build is not a link
    missing = missing_tools()
    if missing:
        raise BuildError(f"the target build needs {', '.join(missing)} on PATH (Debian: apt-get install "
                         "gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm)")
    folder = (Path(gen.out_dir) / TARGET_DIR).resolve()  # the commands below run in it: no relative path in them
    t0 = time.perf_counter()
    _run(["make", f"-j{max(1, jobs)}", "all"], folder, 600, "make (target)")
    build_s = time.perf_counter() - t0
    host = parse_output(_run([str(folder / "test_host")], folder, 120, "test_host").stdout, gen.real)
    qemu = ["qemu-system-arm", "-machine", target.machine, "-nographic", "-monitor", "none", "-serial", "none",
            "-semihosting-config", "enable=on,target=native", "-icount", "shift=0", "-kernel", "image.elf"]
    t0 = time.perf_counter()
    p = _run(qemu, folder, _QEMU_TIMEOUT, f"qemu-system-arm -machine {target.machine}")
    qemu_s = time.perf_counter() - t0
    tgt = parse_output(p.stdout, gen.real)
    if not tgt["done"]:
        raise BuildError(f"the image did not finish in qemu-system-arm -machine {target.machine}")
    ref = casadi_reference(gen.spec, gen.real, gen.manifest["step"])
    frames = _stack_usage(folder)
    real_bytes = 4 if gen.real == "float" else 8
    calib = tgt["calibration"]
    rows = []
    for cs in gen.spec.controllers:
        c, stem = cs.index, f"mascot_ctrl{cs.index}"
        err_host, same = _compare(tgt, host, c)
        err_ca = max(_rel(np.asarray(tgt[k][c]), np.asarray(ref[c][k])) for k in ("xi0", "u", "xi"))
        size = _sizes(folder, f"build/{stem}.o")
        work = gen.manifest["work"]
        sz_w = max(1, work[cs.name]["w"], work[cs.name + "_init"]["w"], work[cs.name + "_step"]["w"] + cs.nxi)
        sz_iw = max(1, *(work[cs.name + e]["iw"] for e in ("", "_init", "_step")))
        ticks, steps = tgt["ticks"].get(c, (0, 1))
        insns = (ticks * CALIBRATION_INSNS / calib / steps) if calib else None
        rows.append({
            "controller": c, "agents": list(cs.agents), "steps": steps,
            "target_vs_host": err_host, "bit_identical": same, "vs_casadi": err_ca,
            "host_vs_casadi": max(_rel(np.asarray(host[k][c]), np.asarray(ref[c][k])) for k in ("xi0", "u", "xi")),
            "flash": size["text"], "static_ram": size["data"] + size["bss"],
            "agent_ram": (cs.nxi + sz_w) * real_bytes + sz_iw * 4,
            "stack_measured": tgt["stack"].get(c), "stack_static": _static_stack(frames, stem, cs.name),
            "instructions": insns,
            "double_helpers": _double_helpers(folder, [f"build/{stem}.o", "build/mascot_agent.o"]),
        })
    tol = TARGET_TOL[gen.real]
    worst = max(r["target_vs_host"] for r in rows)
    return {
        "target": target.name, "machine": target.machine, "fpu": target.fpu, "real": gen.real,
        "controllers": rows, "agent_object": _sizes(folder, "build/mascot_agent.o"),
        "image": _sizes(folder, "image.elf"), "max_target_vs_host": worst, "tolerance": tol,
        "passed": bool(worst <= tol and all(not r["double_helpers"] for r in rows)
                       if target.name == "cortex-m4f" and gen.real == "float" else worst <= tol),
        "bit_identical": all(r["bit_identical"] for r in rows),
        "instructions_counted": calib is not None and calib > 0,
        "calibration_ticks": calib, "build_s": build_s, "qemu_s": qemu_s,
    }
