"""`torus-bench models [--json]`: the paper's robot table, read back from the loaded MJCF models,
and the URDF systems of robots/systems with their limits.

Nothing here is retyped from the paper: lengths are distances between bodies and sites, masses
are MuJoCo's `body_mass`, limits the motors' `ctrlrange`, base positions the shoulders' world
positions. Comparing the output with the paper's Sec. 7 table is the test of the models.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from torus_bench.cli.output import print_json
from torus_bench.model.spatial import build_spatial_system
from torus_bench.model.system import BAR_BODY, JOINTS_PER_ARM, SYSTEM_ARMS, SYSTEMS, model_file
from torus_bench.model.system_file import system_file_names

LB = 0.45359237  # [kg] one pound, for the paper's payloads in lb
SOURCE = "Larochelle & McCarthy (1991), Sec. 7 table; read back from robots/mjcf"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "models", help="print the robots' table (lengths, masses, limits) from the models",
        description="Print the paper's robot table for the built models: link lengths and "
                    "masses, motor limits, base positions and spacing, the workpiece bar's "
                    "length and default payload, all read back from the loaded MJCF files.",
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(handler=_run)


def _distance(a: Any, b: Any) -> float:
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b)))


def read_model(name: str) -> dict[str, Any]:
    """The table's numbers for one system, from MuJoCo's model compiled from its scene.xml."""
    import mujoco


    path = model_file(name, scene=True)
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)  # world positions of the (fixed) shoulders at qpos0

    def body(n: str) -> Any:
        return m.body(n)

    arms: dict[str, Any] = {}
    for arm in SYSTEM_ARMS[name]:
        upper, fore = body(f"{arm}_K"), body(f"{arm}_L")
        motors = {}
        for joint in JOINTS_PER_ARM:
            act = m.actuator(f"{arm}_{joint}")
            lo, hi = (float(x) for x in act.ctrlrange)
            motors[joint] = {"max_n_m": hi, "min_n_m": lo}
        arms[arm] = {
            "base_xz_m": [float(d.xpos[upper.id][0]), float(d.xpos[upper.id][2])],
            "K": {"length_m": _distance(fore.pos, 0.0), "mass_kg": float(upper.mass[0]),
                  "inertia_kg_m2": float(upper.inertia[1])},
            "L": {"length_m": _distance(m.site(f"{arm}_wrist").pos, 0.0),
                  "mass_kg": float(fore.mass[0]), "inertia_kg_m2": float(fore.inertia[1])},
            "motors": motors,
        }
    bar = body(BAR_BODY)
    bar_length = _distance(m.site("bar_left_end").pos, m.site("bar_right_end").pos)
    out: dict[str, Any] = {
        "system": name,
        "file": f"{path.parent.name}/{model_file(name).name}",
        "arms": arms,
        "bar": {"length_m": bar_length, "default_payload_kg": float(bar.mass[0]),
                "default_payload_lb": float(bar.mass[0]) / LB},
        "gravity_m_s2": float(-m.opt.gravity[2]),
        "base_spacing_m": None,
    }
    if len(arms) == 2:
        out["base_spacing_m"] = _distance(arms["left"]["base_xz_m"], arms["right"]["base_xz_m"])
    return out


def read_urdf_system(name: str) -> dict[str, Any]:
    """One system file's arms and limits, read back from the built Pinocchio model."""
    system = build_spatial_system(name)
    lower, upper = system.position_limits
    arms = {}
    for arm, idx in system.arm_joints.items():
        ix = list(idx)
        arms[arm] = {
            "joints": [system.joint_names[i] for i in ix],
            "effort_n_m": system.torque_limits[ix].tolist(),
            "velocity_rad_s": system.velocity_limits[ix].tolist(),
            "acceleration_rad_s2": [None if a == float("inf") else a
                                    for a in system.acceleration_limits[ix].tolist()],
            "range_rad": [[lo, hi] for lo, hi in zip(lower[ix].tolist(), upper[ix].tolist(), strict=True)],
        }
    return {"system": system.name, "file": system.file, "arms": arms,
            "object": {"size_m": system.object_size.tolist(), "default_payload_kg": system.payload}}


def _run(args: argparse.Namespace) -> int:
    models = [read_model(name) for name in SYSTEMS]
    urdf = [read_urdf_system(name) for name in system_file_names()]
    if args.json:
        print_json({"source": SOURCE, "models": models, "urdf_systems": urdf})
        return 0
    print(f"Robots of the paper ({SOURCE})")
    print(f"  {'model':<6} {'arm':<6} {'base x,z [m]':>13}  {'K [m]':>7} {'K [kg]':>7}  "
          f"{'L [m]':>7} {'L [kg]':>7}  motor limits theta / phi / psi [N m]")
    for model in models:
        for arm, a in model["arms"].items():
            bx, bz = a["base_xz_m"]
            lim = " / ".join(f"{mo['min_n_m']:g}..{mo['max_n_m']:g}" for mo in a["motors"].values())
            print(f"  {model['system']:<6} {arm:<6} {bx:>+6.3f},{bz:>+6.3f}  "
                  f"{a['K']['length_m']:>7.4f} {a['K']['mass_kg']:>7.2f}  "
                  f"{a['L']['length_m']:>7.4f} {a['L']['mass_kg']:>7.2f}  {lim}")
    print(f"  {'model':<6} workpiece H (the bar; its mass is the payload)")
    for model in models:
        b = model["bar"]
        print(f"  {model['system']:<6} length {b['length_m']:.4f} m, default payload "
              f"{b['default_payload_kg']:.4f} kg ({b['default_payload_lb']:.4g} lb)")
    for model in models:
        if model["base_spacing_m"] is not None:
            print(f"  {model['system']}: base spacing {model['base_spacing_m']:.4f} m")
    gravities = sorted({model["gravity_m_s2"] for model in models})
    print(f"  gravity {', '.join(f'{g:g}' for g in gravities)} m/s^2 along -z")
    if urdf:
        print("URDF systems (robots/systems; example-robot-data's URDFs): per arm, joints, "
              "effort [N m] / velocity [rad/s] / acceleration [rad/s^2] limits")
    for model in urdf:
        size = " x ".join(f"{x:g}" for x in model["object"]["size_m"])
        print(f"  {model['system']}: box {size} m, default payload "
              f"{model['object']['default_payload_kg']:g} kg")
        for arm, a in model["arms"].items():
            acc = ", ".join("-" if x is None else f"{x:g}" for x in a["acceleration_rad_s2"])
            print(f"    {arm:<6} {len(a['joints'])} joints  effort "
                  f"{', '.join(f'{x:g}' for x in a['effort_n_m'])}  velocity "
                  f"{', '.join(f'{x:g}' for x in a['velocity_rad_s'])}  acceleration {acc}")
    return 0
