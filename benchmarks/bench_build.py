"""Build and kinematics speed, side by side with the raw libraries, in one run.

For SCARA assemblies of 3, 4, 8, 16 and 24 joint modules it measures:

- cold build: YAML spec -> URDF + MuJoCo model + Pinocchio model, with every cache off
  (a new expander, so the module xacro files are parsed and every expansion runs xacro);
- cold build, libraries loaded: the same, with the xacro files already parsed (a new
  configuration in a running program);
- cold build with the xacro shortcuts off (``MODROBOT_XACRO_SHORTCUTS=0``: xacro's own
  parser, copies and text evaluation, in the same sandbox);
- cached build: the same spec again (in-memory caches warm);
- ``kin.fk`` and ``kin.jacobian`` against the raw Pinocchio calls they wrap;
- the ``modrobot build`` command's wall time (a new process), disk cache on and off.

Run: ``python benchmarks/bench_build.py [--markdown docs/benchmarks.md]``; with
``--shortcuts-only`` just the cold builds with the shortcuts on and off (printed as the
Markdown table).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import best_of, machine, write_section

from modrobot import Assembly, Spec
from modrobot.assembly import assembly as assembly_module
from modrobot.assembly.xacro.expansion import Expander

ROOT = Path(__file__).resolve().parent.parent
DOFS = (3, 4, 8, 16, 24)


def scara_yaml(dof: int) -> str:
    joints = "\n".join(["  - {module: scara_joint, yaw: 1.57}"] + ["  - scara_joint"] * (dof - 1))
    return f"name: scara_{dof}dof\nmodules:\n  - scara_base\n{joints}\n  - scara_ee\n"


def build(text: str) -> Assembly:
    asm = Assembly.from_spec(Spec.from_text(text, "bench.yaml"))
    asm.compile()
    return asm


def cold(text: str, fresh_libraries: bool, shortcuts: bool = True) -> float:
    os.environ["MODROBOT_NO_CACHE"] = "1"
    try:
        shared = Expander(use_cache=False, shortcuts=shortcuts)

        def run() -> None:
            assembly_module._EXPANDER = (
                Expander(use_cache=False, shortcuts=shortcuts) if fresh_libraries else shared
            )
            build(text)

        run()
        return best_of(run, repeat=9)
    finally:
        del os.environ["MODROBOT_NO_CACHE"]
        assembly_module._EXPANDER = Expander()


def disk_cached(text: str) -> float:
    """A build whose expansions come from the disk cache (a new process, the spec built
    before): fresh in-memory caches, warm disk."""
    build(text)  # make sure the disk holds the expansions

    def run() -> None:
        assembly_module._EXPANDER = Expander(use_cache=True)
        assembly_module._COMPILED.clear()
        build(text)

    run()
    result = best_of(run, repeat=9)
    assembly_module._EXPANDER = Expander()
    return result


def stages(text: str) -> dict[str, float]:
    """Time of each stage of one cold build (libraries loaded), median of 9 [s]."""
    from modrobot.assembly.outputs.mjcf import SimOptions, compile_spec, robot_spec
    from modrobot.assembly.urdf import compose
    from modrobot.kinematics.model import build_model

    expander = Expander(use_cache=False)
    asm = Assembly.from_spec(Spec.from_text(text, "bench.yaml"))
    compose(asm.name, asm.instances, expander)
    urdf = asm.urdf
    out = {
        "parse + resolve": best_of(lambda: Assembly.from_spec(Spec.from_text(text, "b.yaml"))),
        "xacro + URDF": best_of(lambda: compose(asm.name, asm.instances, expander)),
        "MuJoCo spec + compile": best_of(
            lambda: compile_spec(robot_spec(urdf, asm.home, SimOptions()))
        ),
        "Pinocchio model": best_of(lambda: build_model(urdf.text)),
    }
    return out


def kinematics_ratio(asm: Assembly) -> dict[str, float]:
    kin = asm.kinematics()
    model, data = pin.Model(kin.model), None
    data = model.createData()
    fid = model.getFrameId(asm.ee_frame)
    q = kin.random_configuration(0)
    n = 20000

    def raw_fk() -> object:
        pin.forwardKinematics(model, data, q)
        return pin.updateFramePlacement(model, data, fid).homogeneous

    def raw_jac() -> object:
        return pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)

    np.testing.assert_allclose(raw_fk(), kin.fk(q))
    return {
        "raw_fk": best_of(raw_fk, number=n),
        "fk": best_of(lambda: kin.fk(q), number=n),
        "raw_jac": best_of(raw_jac, number=n),
        "jac": best_of(lambda: kin.jacobian(q), number=n),
    }


def cli_wall(spec: Path, no_cache: bool) -> float:
    env = dict(os.environ)
    if no_cache:
        env["MODROBOT_NO_CACHE"] = "1"
    times = []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(5):
            start = time.perf_counter()
            subprocess.run(
                [sys.executable, "-m", "modrobot", "build", str(spec), "-o", f"{tmp}/out"],
                check=True,
                capture_output=True,
                env=env,
            )
            times.append(time.perf_counter() - start)
    return float(np.median(times))


def shortcuts_table(rows: list[tuple[int, float, float]]) -> list[str]:
    """Markdown lines of the cold builds with the shortcuts on and off, by DoF."""
    lines = [
        "Cold build (every cache off, xacro files parsed anew) with the xacro shortcuts on "
        "and off (`MODROBOT_XACRO_SHORTCUTS=0`: xacro's own parser, copies and text "
        "evaluation, in the same sandbox):",
        "",
        "| DoF | shortcuts on | shortcuts off | off / on |",
        "| ---: | ---: | ---: | ---: |",
    ]
    lines += [
        f"| {d} | {on * 1e3:.2f} ms | {off * 1e3:.2f} ms | {off / on:.2f} |" for d, on, off in rows
    ]
    return lines


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--markdown", type=Path, help="write the results into this file")
    parser.add_argument(
        "--shortcuts-only",
        action="store_true",
        help="only the cold builds with the xacro shortcuts on and off (printed)",
    )
    args = parser.parse_args()

    if args.shortcuts_only:
        pairs = []
        for dof in DOFS:
            text = scara_yaml(dof)
            build(text)  # warm imports
            on = cold(text, fresh_libraries=True)
            off = cold(text, fresh_libraries=True, shortcuts=False)
            pairs.append((dof, on, off))
            print(f"{dof:2d} DoF: cold {on * 1e3:6.2f} ms, shortcuts off {off * 1e3:6.2f} ms")
        print("\n".join(["", *shortcuts_table(pairs)]))
        return 0

    rows = []
    plain = []
    for dof in DOFS:
        text = scara_yaml(dof)
        build(text)  # warm imports
        cold_fresh = cold(text, fresh_libraries=True)
        cold_plain = cold(text, fresh_libraries=True, shortcuts=False)
        plain.append((dof, cold_fresh, cold_plain))
        cold_loaded = cold(text, fresh_libraries=False)
        from_disk = disk_cached(text)
        build(text)
        cached = best_of(lambda text=text: build(text), repeat=9, number=20)
        ratio = kinematics_ratio(build(text))
        rows.append((dof, cold_fresh, cold_loaded, from_disk, cached, ratio))
        print(
            f"{dof:2d} DoF: cold {cold_fresh * 1e3:6.2f} ms (shortcuts off "
            f"{cold_plain * 1e3:6.2f} ms), cold (libraries loaded) "
            f"{cold_loaded * 1e3:6.2f} ms, disk cache {from_disk * 1e3:6.2f} ms, cached "
            f"{cached * 1e3:6.3f} ms, fk "
            f"{ratio['fk'] / ratio['raw_fk']:.2f}x raw, jacobian "
            f"{ratio['jac'] / ratio['raw_jac']:.2f}x raw",
            flush=True,
        )
    stage = stages(scara_yaml(4))
    cli_cached = cli_wall(ROOT / "examples" / "scara_4dof.yaml", no_cache=False)
    cli_cold = cli_wall(ROOT / "examples" / "scara_4dof.yaml", no_cache=True)
    print(f"modrobot build (new process): {cli_cached:.2f} s disk cache on, {cli_cold:.2f} s off")

    lines = [
        "## Build and kinematics",
        "",
        f"Measured with `python benchmarks/bench_build.py --markdown docs/benchmarks.md` on "
        f"{machine()}, {time.strftime('%Y-%m-%d')}. SCARA assemblies (base, n joint modules, "
        "end effector); times are medians.",
        "",
        "| DoF | cold build | cold, xacro files parsed | from disk cache | cached build | "
        "`fk` | raw `fk` | ratio | `jacobian` | raw | ratio |",
        "| ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for dof, cf, cl, cd, ca, r in rows:
        lines.append(
            f"| {dof} | {cf * 1e3:.2f} ms | {cl * 1e3:.2f} ms | {cd * 1e3:.2f} ms | "
            f"{ca * 1e3:.3f} ms | "
            f"{r['fk'] * 1e6:.2f} µs | {r['raw_fk'] * 1e6:.2f} µs | {r['fk'] / r['raw_fk']:.2f} | "
            f"{r['jac'] * 1e6:.2f} µs | {r['raw_jac'] * 1e6:.2f} µs | "
            f"{r['jac'] / r['raw_jac']:.2f} |"
        )
    lines += ["", *shortcuts_table(plain)]
    lines += [
        "",
        "Stages of a cold 4 DoF build (xacro files parsed):",
        "",
        "| stage | time |",
        "| --- | ---: |",
    ]
    lines += [f"| {k} | {v * 1e3:.2f} ms |" for k, v in stage.items()]
    lines += [
        "",
        f"`modrobot build examples/scara_4dof.yaml`, a new process, wall time: "
        f"{cli_cached:.2f} s (disk cache on), {cli_cold:.2f} s (`MODROBOT_NO_CACHE=1`).",
    ]
    if args.markdown:
        write_section(args.markdown, "bench-build", "\n".join(lines))
        print(f"wrote {args.markdown}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
