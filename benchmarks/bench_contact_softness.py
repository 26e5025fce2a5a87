"""A measurement, not a test: MuJoCo's soft contact on a minimal squeeze grip (issue 15: is
the contact replay's slip MuJoCo's softness or the plan and controller?). A free bar of the
x-z plane (0.762 m, the pair's cross-section) between two 10 mm x 60 mm x 60 mm pads with
the pair_contact model's contact settings (condim 3, elliptic cone, solref 0.005 s, solimp 0.99 0.999 0.0001,
implicitfast, dt 0.25 ms, 200 N squeeze, mu 0.5). No arm, no plan.

    .venv/bin/python benchmarks/bench_contact_softness.py

Measured (this machine, MuJoCo 4.0.1; the run prints its own numbers):

- static hold, left pad fixed, right pad pressed by a 200 N motor, 16 kg bar (friction use
  (m g / 2) / (mu F) = 0.78): the bar creeps down at a constant 1.22 mm/s with impratio 1,
  0.104 mm/s with 10, 0.011 mm/s with 100 (solimp 0.9999: 0.044 mm/s). noslip_iterations
  (20, 50, 100; Newton or PGS) changes nothing, to the last digit.
- carried: both pads on x/z slides (z: a PD kp 2e4 N/m, kd 300 N s/m, integrated implicitly,
  plus the feedforward of their share of the weight and inertia), bar carried along
  z = 0.05 sin(10 t) for 1 s at 6 kg (use <= 0.44): the bar slips 2.58 mm on 0.1 kg pads,
  1.88 mm with impratio 100, 0.36 mm on 1 kg pads, 0.053 mm on 10 kg pads, 20 mm on 10 g
  pads; less with the Euler integrator (0.75 mm), a smaller kd (30: 0.92 mm), a stiffer
  solref (0.002 s: 1.35 mm) or dt 0.1 ms (1.46 mm). The slip rate follows the tangential
  force: light pads pressed on a heavy body slide in MuJoCo well inside the cone.
"""

from __future__ import annotations

import mujoco
import numpy as np

_CONTACT = ('solref="0.005 1" solimp="{solimp} 0.0001 0.5 2" friction="0.5 0 0" condim="3"')
_OPTION = ('<option timestep="0.00025" gravity="0 0 -9.81" integrator="implicitfast" '
           'cone="elliptic" impratio="{impratio}" iterations="200" tolerance="1e-12" '
           'noslip_iterations="{noslip}"/>')
_BAR = """
 <body name="bar">
  <joint name="bx" type="slide" axis="1 0 0"/><joint name="bz" type="slide" axis="0 0 1"/>
  <joint name="ba" type="hinge" axis="0 -1 0"/>
  <inertial pos="0 0 0" mass="{mass}" diaginertia="1e-3 {inertia} {inertia}"/>
  <geom name="bar" type="box" size="0.3810001 0.018 0.018" contype="0" conaffinity="1"/>
 </body>"""

STATIC = """<mujoco>{option}<default><geom {contact}/></default><worldbody>
 <geom name="lpad" type="box" pos="-0.386 0 0" size="0.005 0.03 0.03" contype="1" conaffinity="0"/>
 <body name="rhand" pos="0.386 0 0"><joint name="rx" type="slide" axis="1 0 0"/>
   <inertial pos="0 0 0" mass="0.1" diaginertia="5e-5 5e-5 5e-5"/>
   <geom name="rpad" type="box" size="0.005 0.03 0.03" contype="1" conaffinity="0"/></body>
{bar}</worldbody><actuator><motor joint="rx"/></actuator></mujoco>"""

CARRIED = """<mujoco>{option}<default><geom {contact}/></default><worldbody>
 <body name="lh" pos="-0.386 0 0"><joint name="lx" type="slide" axis="1 0 0"/>
   <joint name="lz" type="slide" axis="0 0 1"/>
   <inertial pos="0 0 0" mass="{pad}" diaginertia="1e-3 1e-3 1e-3"/>
   <geom type="box" size="0.005 0.03 0.03" contype="1" conaffinity="0"/></body>
 <body name="rh" pos="0.386 0 0"><joint name="rx" type="slide" axis="1 0 0"/>
   <joint name="rz" type="slide" axis="0 0 1"/>
   <inertial pos="0 0 0" mass="{pad}" diaginertia="1e-3 1e-3 1e-3"/>
   <geom type="box" size="0.005 0.03 0.03" contype="1" conaffinity="0"/></body>
{bar}</worldbody><actuator>
 <motor joint="lx"/><general joint="lz" biastype="affine" biasprm="0 -2e4 -300"/>
 <motor joint="rx"/><general joint="rz" biastype="affine" biasprm="0 -2e4 -300"/>
</actuator></mujoco>"""

LENGTH = 0.762
SQUEEZE = 200.0


def _xml(template: str, mass: float, impratio: float = 1.0, noslip: int = 0,
         solimp: str = "0.99 0.999", **extra: float) -> str:
    bar = _BAR.format(mass=mass, inertia=mass * LENGTH**2 / 12.0)
    return template.format(option=_OPTION.format(impratio=impratio, noslip=noslip),
                           contact=_CONTACT.format(solimp=solimp), bar=bar, **extra)


def static_creep(mass: float, **kw: float) -> float:
    """Sinking speed of the squeezed bar after 0.5 s of holding [m/s]."""
    m = mujoco.MjModel.from_xml_string(_xml(STATIC, mass, **kw))
    d = mujoco.MjData(m)
    for _ in range(2000):
        d.ctrl[0] = -SQUEEZE
        mujoco.mj_step(m, d)
    return -float(d.qvel[m.jnt_dofadr[m.joint("bz").id]])


def carried_slip(pad: float, mass: float = 6.0, **kw: float) -> float:
    """Largest |z_bar - z_pad| over 1 s of carrying along z = 0.05 sin(10 t) [m]."""
    m = mujoco.MjModel.from_xml_string(_xml(CARRIED, mass, pad=pad, **kw))
    d = mujoco.MjData(m)
    amp, w = 0.05, 10.0
    z = {n: m.jnt_qposadr[m.joint(n).id] for n in ("lz", "rz", "bz")}
    for n in ("lz", "rz", "bz"):
        d.qvel[m.jnt_dofadr[m.joint(n).id]] = amp * w
    worst = 0.0
    for k in range(4000):
        t = k * m.opt.timestep
        ref, vel, acc = amp * np.sin(w * t), amp * w * np.cos(w * t), -amp * w * w * np.sin(w * t)
        share = (0.5 * mass + pad) * (9.81 + acc)
        lift = share + 2e4 * ref + 300.0 * vel  # ctrl of the affine PD: force = ctrl - kp z - kd z'
        d.ctrl[:] = [SQUEEZE, lift, -SQUEEZE, lift]
        mujoco.mj_step(m, d)
        worst = max(worst, abs(d.qpos[z["bz"]] - d.qpos[z["lz"]]), abs(d.qpos[z["bz"]] - d.qpos[z["rz"]]))
    return worst


def main() -> None:
    print("static hold, 16 kg bar, 200 N squeeze, mu 0.5 (friction use 0.78): creep [mm/s]")
    for impratio in (1.0, 10.0, 100.0):
        print(f"  impratio {impratio:5g}: {1e3 * static_creep(16.0, impratio=impratio):.4f}")
    print(f"  impratio     1, noslip_iterations 50: {1e3 * static_creep(16.0, noslip=50):.4f}")
    print("carried along z = 0.05 sin(10 t) for 1 s, 6 kg bar (friction use <= 0.44): slip [mm]")
    for pad, impratio in ((0.1, 1.0), (0.1, 100.0), (1.0, 1.0), (10.0, 1.0), (0.01, 1.0)):
        print(f"  pads {pad:5g} kg, impratio {impratio:5g}: "
              f"{1e3 * carried_slip(pad, impratio=impratio):.3f}")


if __name__ == "__main__":
    main()
