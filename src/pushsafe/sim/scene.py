"""The MuJoCo scene of the pushing experiment, generated from a :class:`Platform`.

World frame as in ``docs/model.md``: ``x`` along the contact line, ``y``
horizontal towards the surface, ``z`` up. The surface normal (from the robot
into the board) is ``n = (0, sin beta0, cos beta0)``. A body rolled by
``phi`` towards the surface has ``z_B = (0, sin phi, cos phi)``, i.e. it is
rotated by ``-phi`` about ``x``; the link is locked at ``alpha0 = beta0 -
phi0`` from ``z_B`` in the same sense, so at ``phi = phi0`` it points along
``n``.

What the scene holds (every choice the paper leaves open is documented here):

* ``vehicle``: a free body with the platform's mass at its origin and the
  principal inertia ``platform.simulation.inertia``. Its origin is the
  vehicle CoM: the frame's centre, where the platform file places the rotors
  and the joint, sits ``platform.com_offset`` behind it (at ``y = -c``), so
  the CoM is ``c`` from the centre towards the surface, as the statics have
  it. Its geoms (a hub, one arm and one propeller disc per rotor) are for
  collision and display only: mass and inertia come from the platform, not
  from the geoms.
* one thrust actuator per rotor on a site at ``(px, py - c)``, gear
  ``[0, 0, 1, 0, 0, km]`` (thrust along ``z_B`` and the yaw reaction
  ``km * t``), first-order lag (``dyntype="filterexact"``, time constant
  ``platform.simulation.motor_time_constant``) and a hard
  ``ctrlrange = [T_min, T_max]``: the engine clips every command.
* ``link``: a child body (no joint: the link is locked) at ``b1`` above the
  frame's centre (``(0, -c, b1)`` from the vehicle CoM), rotated by
  ``alpha0``; it carries ``m_e`` (minus the tip's mass) placed so that the
  link CoM is at ``b2`` from the joint.
* ``tip``: the end effector, a cylinder of radius :data:`TIP_RADIUS` whose
  axis is the body ``x`` axis (perpendicular to the push plane), on a slide
  joint along the link (the spring behind the tip, :class:`ScenePhysics`).
  Its front is at ``platform.tip_distance`` from the joint with the spring
  relaxed. Contact and friction: :class:`ScenePhysics` (every physical
  number of the scene is there, each with its reason).
* ``crane`` (fixed to the world) holding ``board`` through a 6-axis
  force/torque sensor (sensors ``ft_force``, ``ft_torque`` at site ``ft``,
  board frame: local ``z`` along ``n``). The board is a box tilted by
  ``beta0`` whose front face passes through the contact point
  :data:`CONTACT_POINT`.
* touch sensors on the tip, the link and the vehicle frame (propellers
  included), so that an episode sees contact and crashes without scanning
  the contact list.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..platform import Platform

__all__ = ["Scene", "ScenePhysics", "build_scene", "crane_pose", "set_drag"]

#: Where the tip touches the board (world frame), m.
CONTACT_POINT = (0.0, 0.0, 2.0)
#: End-effector cylinder radius and half length, m (the paper's cylindrical tip).
TIP_RADIUS = 0.02
TIP_HALF_LENGTH = 0.05
#: Mass of the sprung tip, kg (taken out of the link's mass ``m_e``).
TIP_MASS = 0.02
#: Travel of the spring either way, m.
TIP_TRAVEL = 0.04
#: Layout of ``MjData.sensordata``: F/T force (3, N) and torque (3, N*m) in the
#: board frame, then the touch sensors of tip, link and frame (N).
SENSOR_FT, SENSOR_TOUCH_TIP, SENSOR_TOUCH_LINK, SENSOR_TOUCH_FRAME = 0, 6, 7, 8
#: Then the tip cylinder's centre in the board frame (3, m; ``z`` along the normal).
SENSOR_TIP_ON_BOARD = 9
#: Default gap between tip and board at the stand-off point, m (see :class:`ScenePhysics`).
STANDOFF = 0.05
#: Height of the F/T sensor mount (the crane) in front of the board's front face, m.
CRANE_GAP = 0.06


@dataclass(frozen=True)
class ScenePhysics:
    """Every physical number of the scene, with the reason it has its value.

    Attributes
    ----------
    timestep : float
        Physics step, s. 1 ms: the stiff contact below needs ``solref``'s time
        constant at least two steps (MuJoCo's stability rule), and the tip's
        impact lasts a few milliseconds.
    contact_timeconst, contact_dampratio : float
        ``solref`` of the tip-board contact: time constant, s, and damping
        ratio. Wood and the hard tip are far stiffer (``1e5``-``1e6`` N/m) than
        the 1.5 kN/m spring behind the tip, so the contact must be the stiff,
        dissipative element and the spring the compliant one, as the paper's
        design intends: 2 ms (two steps, the stiffest MuJoCo resolves here),
        critically damped. Measured (``tests/sim/test_contact.py``): about 1 mm
        penetration at impact and a restitution set by the spring's damping.
        MuJoCo's default (20 ms) is as soft as the spring and returned 75-83 %
        of the impact speed whatever the spring damping.
    contact_solimp : tuple of float
        ``solimp`` (``dmin, dmax, width``): 0.95-0.99 impedance within 1 mm, a
        hard contact.
    friction : float
        Sliding friction of sandpaper on wood (dry sandpaper on wood is about
        0.8-1.5; the sweep samples it). ``condim = 3``: sliding friction only,
        which is all the contact model uses; the tip's two contact points along
        the cylinder resist twisting by themselves.
    noslip_iterations : int
        Post-solver friction iterations: MuJoCo's soft friction creeps under a
        steady tangential load (mm/s); with these the tip only slips where the
        friction cone is exceeded. The same in every episode.
    tip_stiffness : float
        Spring behind the tip, N/m (a compliant tip as in the paper's design).
    tip_damping : float
        Damping of that spring, N*s/m. The paper gives none: a coil spring in a
        sliding guide with a sandpaper pad. 35 N*s/m is a damping ratio of about
        0.3 for the 2.3 kg vehicle on the spring (``c / (2 sqrt(k m))``), a
        lightly damped guide; more damping means a less elastic impact (the
        test measures it).
    drag : float
        Linear drag on the vehicle's translation, N*s/m (world frame). Rotor
        drag of a multirotor is close to linear in the airspeed with a
        mass-normalised coefficient of 0.2-0.5 1/s (Faessler, Franchi and
        Scaramuzza, RA-L 2018, identified about 0.3-0.4 1/s on a 0.8 kg
        quadrotor); 0.3 1/s times 2.3 kg is 0.7 N*s/m.
    board_half : tuple of float
        Board half sizes (along the contact line, along the surface,
        thickness), m: 2 m by 3 m, far larger than any drift that still counts
        as a push; a tip leaving it is its own outcome (``tip off board``).
    """

    timestep: float = 0.001
    contact_timeconst: float = 0.002
    contact_dampratio: float = 1.0
    contact_solimp: tuple[float, float, float] = (0.95, 0.99, 0.001)
    friction: float = 1.2
    noslip_iterations: int = 10
    tip_stiffness: float = 1500.0
    tip_damping: float = 35.0
    drag: float = 0.7
    board_half: tuple[float, float, float] = (1.0, 1.5, 0.012)


#: The default physics.
PHYSICS = ScenePhysics()
#: Physics time step, s (the default's).
TIMESTEP = PHYSICS.timestep
#: Board half sizes of the default scene, m.
BOARD_HALF = PHYSICS.board_half
#: The defaults of the spring behind the tip, N/m and N*s/m.
TIP_STIFFNESS = PHYSICS.tip_stiffness
TIP_DAMPING = PHYSICS.tip_damping


def crane_pose(contact_point, beta0: float, board_half=BOARD_HALF):
    """Position (world, m) and MJCF quaternion of the crane holding a board tilted by ``beta0``.

    The board's front face passes through ``contact_point``; the crane (the
    F/T sensor's mount) sits :data:`CRANE_GAP` behind the board. The one place
    this offset is written (the sweep turns the board with it).
    """
    n = (0.0, math.sin(beta0), math.cos(beta0))
    off = 2 * board_half[2] + CRANE_GAP
    pos = tuple(contact_point[i] + off * n[i] for i in range(3))
    return pos, (math.cos(-beta0 / 2), math.sin(-beta0 / 2), 0.0, 0.0)


@dataclass(frozen=True)
class Scene:
    """A generated scene and the geometry the controller and the episode need.

    Attributes
    ----------
    xml : str
        The MJCF document.
    beta0, phi0 : float
        Surface orientation and the roll the link is locked for, rad.
    alpha0 : float
        Locked link angle ``beta0 - phi0``, rad.
    normal : tuple of float
        Surface normal ``n`` (world), pointing into the board.
    contact_point : tuple of float
        Where the tip's front touches the board, m (world).
    contact_position : tuple of float
        Vehicle CoM position with the tip touching the board at ``phi0`` and
        the spring relaxed, m (world).
    standoff : float
        Gap between tip and board at the stand-off point, m.
    standoff_position : tuple of float
        Vehicle CoM at the stand-off point: level (roll 0, the hover attitude
        the position controller holds), the tip ``standoff`` in front of the
        contact point along ``-n``, m (world).
    tip_mass : float
        Mass of the sprung tip, kg.
    system_com : tuple of float
        Centre of mass of vehicle, link and tip in the vehicle frame (relative
        to the vehicle CoM), m.
    system_inertia : tuple of float
        Approximate principal moments of inertia of vehicle plus link about
        their common CoM, kg*m^2 (for controller gains).
    pivot_inertia : float
        Roll inertia of vehicle plus link about the tip's contact line,
        kg*m^2 (the body pivots about it in contact).
    """

    xml: str
    beta0: float
    phi0: float
    alpha0: float
    normal: tuple[float, float, float]
    contact_point: tuple[float, float, float]
    contact_position: tuple[float, float, float]
    standoff: float
    tip_mass: float
    system_com: tuple[float, float, float]
    system_inertia: tuple[float, float, float]
    pivot_inertia: float

    standoff_position: tuple[float, float, float]
    physics: ScenePhysics = PHYSICS

    def compile(self):
        """The compiled ``mujoco.MjModel`` (drag set on the vehicle's translation).

        Raises
        ------
        PushsafeError
            One line, if MuJoCo refuses the model.
        """
        from ..errors import PushsafeError, require

        mujoco = require("mujoco", "sim")
        try:
            m = mujoco.MjModel.from_xml_string(self.xml)
        except Exception as exc:  # noqa: BLE001 - MuJoCo raises ValueError or its own
            msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise PushsafeError(f"platform: MuJoCo refuses the scene ({msg})") from None
        set_drag(m, self.physics.drag)
        return m

    def with_standoff(self, standoff: float) -> Scene:
        """The same scene with another stand-off gap, m (the compiled model does not change)."""
        d = standoff - self.standoff
        pos = tuple(self.standoff_position[i] - d * self.normal[i] for i in range(3))
        return replace(self, standoff=float(standoff), standoff_position=pos)


def set_drag(model, drag: float) -> None:
    """Linear drag ``drag`` (N*s/m) on the vehicle's translation (its free joint's first 3 dofs).

    MJCF gives a free joint one damping for all six dofs; the rotation is left
    undamped (the attitude loop's own damping dominates).
    """
    import mujoco

    vid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "vehicle")
    j = int(model.body_dofadr[vid])
    model.dof_damping[j : j + 3] = drag


def _quat_x(angle: float) -> str:
    """MJCF quaternion (w x y z) of a rotation by ``angle`` (rad) about ``x``."""
    return f"{math.cos(angle / 2):.12g} {math.sin(angle / 2):.12g} 0 0"


def _f(v: float) -> str:
    return f"{v:.9g}"


def build_scene(
    platform: Platform,
    beta0: float,
    phi0: float,
    *,
    standoff: float = STANDOFF,
    physics: ScenePhysics = PHYSICS,
) -> Scene:
    """Generate the MJCF scene of ``platform`` pushing on a board tilted by ``beta0``.

    Parameters
    ----------
    platform
        The vehicle.
    beta0, phi0 : float
        Surface orientation and the roll the link is locked for, rad
        (magnitudes, inside the statics' domain).
    standoff
        Gap between tip and board at the stand-off point, m, where the
        position controller brings the vehicle before the switch to attitude
        control (default :data:`STANDOFF`).
    physics
        The physical numbers (default :data:`PHYSICS`).

    Returns
    -------
    Scene
    """
    from ..errors import DomainError
    from ..statics import domain, domain_message

    _, _, _, valid = domain(beta0, phi0)
    if not bool(valid) or beta0 < 0:
        raise DomainError(domain_message(beta0, phi0))
    p = platform
    off = p.com_offset  # the vehicle CoM is `off` along y from the frame's centre
    alpha0 = beta0 - phi0
    sa, ca = math.sin(alpha0), math.cos(alpha0)
    n = (0.0, math.sin(beta0), math.cos(beta0))
    zb = (0.0, math.sin(phi0), math.cos(phi0))
    L = p.tip_distance
    P = CONTACT_POINT
    g_c = tuple(P[i] - p.b1 * zb[i] - L * n[i] for i in range(3))
    if off:  # the CoM is `off` along y_B = (0, cos phi, -sin phi) from the centre
        g_c = (g_c[0], g_c[1] + off * math.cos(phi0), g_c[2] - off * math.sin(phi0))

    # link + tip masses: the tip cylinder centre sits at L - r from the joint
    m_tip = TIP_MASS if p.m_e <= 0 else min(TIP_MASS, 0.2 * p.m_e)
    m_link = max(p.m_e - m_tip, 0.0)
    z_tip = L - TIP_RADIUS
    if m_link > 0:
        z_link = (p.m_e * p.b2 - m_tip * z_tip) / m_link
    else:
        z_link = 0.0
    rod = max(L, 0.05)
    i_link = max(m_link * rod**2 / 12.0, 1e-6)
    i_link_axial = max(m_link * 0.01**2 / 2, 1e-7)
    i_tip = m_tip * (3 * TIP_RADIUS**2 + (2 * TIP_HALF_LENGTH) ** 2) / 12.0

    # approximate system inertia about the common CoM (for controller gains)
    m_tot = p.mass + p.m_e + (m_tip if p.m_e <= 0 else 0.0)
    ge = (0.0, p.b2 * sa - off, p.b1 + p.b2 * ca)  # link CoM relative to the vehicle CoM
    c = tuple(p.m_e * ge[i] / m_tot for i in range(3))
    ix, iy, iz = p.simulation.inertia
    j_rod = p.m_e * L**2 / 12.0
    jx = ix + j_rod + p.m_e * (ge[1] ** 2 + ge[2] ** 2) - m_tot * (c[1] ** 2 + c[2] ** 2)
    jy = iy + j_rod * ca**2 + p.m_e * ge[2] ** 2 - m_tot * c[2] ** 2
    jz = iz + j_rod * sa**2 + p.m_e * ge[1] ** 2 - m_tot * c[1] ** 2

    # frame geometry for collision and display, about the frame's centre
    r_arm = float(np.max(np.hypot(p.px, p.frame_py)))
    pts = np.column_stack([p.px, p.frame_py])
    dmin = min(
        float(np.linalg.norm(pts[i] - pts[j]))
        for i in range(len(pts))
        for j in range(i + 1, len(pts))
    )
    r_prop = max(min(0.127, 0.45 * dmin), 0.02)
    hub = max(0.25 * r_arm, 0.04)
    h_prop = 0.04

    y0 = _f(-off) if off else "0"  # the frame's centre, in the vehicle (CoM) frame
    at_centre = f' pos="0 {y0} 0"' if off else ""
    geoms = [
        f'<geom name="hub" class="frame" type="box"{at_centre} size="{_f(hub)} {_f(hub)} 0.025"/>',
        f'<geom name="battery" class="frame" type="box" pos="0 {y0} -0.045" '
        f'size="{_f(hub * 0.8)} {_f(hub * 0.45)} 0.02" rgba="0.25 0.25 0.3 1"/>',
    ]
    sites = []
    actuators = []
    for i, (r, ry) in enumerate(zip(p.rotors, p.py, strict=True)):
        y = _f(ry)  # the hub relative to the vehicle CoM
        geoms.append(
            f'<geom name="arm{i}" class="frame" type="capsule" size="0.012" '
            f'fromto="0 {y0} 0 {_f(r.px)} {y} {_f(h_prop - 0.01)}"/>'
        )
        color = "0.85 0.35 0.2 0.55" if r.km >= 0 else "0.2 0.5 0.85 0.55"
        geoms.append(
            f'<geom name="prop{i}" class="frame" type="cylinder" '
            f'pos="{_f(r.px)} {y} {_f(h_prop)}" size="{_f(r_prop)} 0.004" rgba="{color}"/>'
        )
        sites.append(f'<site name="rotor{i}" pos="{_f(r.px)} {y} 0" size="0.01" rgba="1 1 0 0"/>')
        actuators.append(
            f'<general name="thrust{i}" site="rotor{i}" gear="0 0 1 0 0 {_f(r.km)}" '
            f'dyntype="filterexact" dynprm="{_f(p.simulation.motor_time_constant)}" '
            f'gainprm="1" biastype="none" ctrllimited="true" '
            f'ctrlrange="{_f(p.t_min)} {_f(p.t_max)}"/>'
        )
    span = r_arm + r_prop + 0.03
    frame_box = f"{_f(span)} {_f(span)} 0.09"

    ph = physics
    bh = ph.board_half
    crane_pos, _ = crane_pose(P, beta0, bh)
    q_board = _quat_x(-beta0)
    contact = (
        f'condim="3" friction="{_f(ph.friction)} 0 0" '
        f'solref="{_f(ph.contact_timeconst)} {_f(ph.contact_dampratio)}" '
        f'solimp="{_vec(ph.contact_solimp)}"'
    )
    link_len = max(L - 2 * TIP_RADIUS - 0.01, 0.01)

    deg_b, deg_f = math.degrees(beta0), math.degrees(phi0)
    title = f"pushsafe: {_esc(p.name)} beta0={deg_b:.6g} phi0={deg_f:.6g}"
    xml = f"""<mujoco model="{title}">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="{_f(ph.timestep)}" integrator="implicitfast" gravity="0 0 {_f(-p.g)}"
    noslip_iterations="{int(ph.noslip_iterations)}">
    <flag autoreset="disable"/>
  </option>
  <visual>
    <global offwidth="1280" offheight="960"/>
    <quality shadowsize="2048"/>
    <headlight ambient="0.45 0.45 0.45" diffuse="0.5 0.5 0.5"/>
  </visual>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.92 0.95 1.0" rgb2="0.55 0.65 0.8"
      width="256" height="256"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.84 0.86" rgb2="0.74 0.76 0.79"
      width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="6 6"/>
    <material name="wood" rgba="0.78 0.62 0.42 1"/>
    <material name="steel" rgba="0.45 0.47 0.5 1"/>
  </asset>
  <default>
    <default class="frame">
      <geom contype="1" conaffinity="0" rgba="0.15 0.15 0.18 1"/>
    </default>
  </default>
  <worldbody>
    <light pos="2 -1 5" dir="-0.3 0.2 -1" diffuse="0.6 0.6 0.6"/>
    <light pos="3 -3 3" dir="-0.6 0.6 -0.3" diffuse="0.35 0.35 0.35" castshadow="false"/>
    <geom name="floor" type="plane" size="6 6 0.1" material="grid" contype="0" conaffinity="0"/>
    <body name="crane" pos="{_vec(crane_pos)}" quat="{q_board}">
      <geom name="crane_beam" type="box" size="0.03 0.03 0.03" pos="0 0 0.03" material="steel"
        contype="0" conaffinity="0"/>
      <geom name="crane_post" type="capsule" size="0.02" fromto="0 0 0.06 0 0 0.5"
        material="steel" contype="0" conaffinity="0"/>
      <body name="board" pos="0 0 {_f(-(bh[2] + CRANE_GAP))}">
        <inertial pos="0 0 0" mass="1.0" diaginertia="0.07 0.07 0.14"/>
        <site name="ft" pos="0 0 {_f(bh[2])}" size="0.02" rgba="0.9 0.1 0.1 1"/>
        <geom name="board" type="box" size="{_vec(bh)}" material="wood"
          contype="0" conaffinity="1" {contact}/>
      </body>
    </body>
    <body name="vehicle" pos="{_vec(g_c)}" quat="{_quat_x(-phi0)}">
      <freejoint name="vehicle"/>
      <inertial pos="0 0 0" mass="{_f(p.mass)}" diaginertia="{_vec(p.simulation.inertia)}"/>
      {chr(10).join("      " + g for g in geoms).strip()}
      {chr(10).join("      " + s for s in sites).strip()}
      <site name="frame_touch" type="box"{at_centre} size="{frame_box}" rgba="0 0 0 0"/>
      <site name="imu" pos="0 0 0" size="0.01"/>
      <body name="link" pos="0 {y0} {_f(p.b1)}" quat="{_quat_x(-alpha0)}">
        <inertial pos="0 0 {_f(z_link)}" mass="{_f(max(m_link, 1e-6))}"
          diaginertia="{_f(i_link)} {_f(i_link)} {_f(i_link_axial)}"/>
        <geom name="joint" class="frame" type="sphere" size="0.02" rgba="0.6 0.6 0.65 1"/>
        <geom name="link" class="frame" type="capsule" size="0.008"
          fromto="0 0 0 0 0 {_f(link_len)}" rgba="0.6 0.6 0.65 1"/>
        <site name="link_touch" type="capsule" size="0.03"
          fromto="0 0 0 0 0 {_f(link_len)}" rgba="0 0 0 0"/>
        <body name="tip" pos="0 0 {_f(z_tip)}">
          <joint name="spring" type="slide" axis="0 0 1" stiffness="{_f(ph.tip_stiffness)}"
            damping="{_f(ph.tip_damping)}" range="{_f(-TIP_TRAVEL)} {_f(TIP_TRAVEL)}"/>
          <inertial pos="0 0 0" mass="{_f(m_tip)}"
            diaginertia="{_f(i_tip)} {_f(i_tip)} {_f(i_tip)}"/>
          <geom name="tip" type="cylinder" size="{_f(TIP_RADIUS)} {_f(TIP_HALF_LENGTH)}"
            quat="0.707106781 0 0.707106781 0" contype="1" conaffinity="0"
            {contact} rgba="0.9 0.55 0.1 1"/>
          <site name="tip_touch" type="box" quat="0.707106781 0 0.707106781 0"
            size="{_f(TIP_RADIUS + 0.01)} {_f(TIP_RADIUS + 0.01)} {_f(TIP_HALF_LENGTH + 0.01)}"
            rgba="0 0 0 0"/>
        </body>
      </body>
    </body>
    <camera name="side" mode="fixed" {_camera(g_c, P, 0.0, 0.0)} fovy="40"/>
    <camera name="oblique" mode="fixed" {_camera(g_c, P, 28.0, 14.0)} fovy="40"/>
  </worldbody>
  <actuator>
    {chr(10).join("    " + a for a in actuators).strip()}
  </actuator>
  <sensor>
    <force name="ft_force" site="ft"/>
    <torque name="ft_torque" site="ft"/>
    <touch name="touch_tip" site="tip_touch"/>
    <touch name="touch_link" site="link_touch"/>
    <touch name="touch_frame" site="frame_touch"/>
    <framepos name="tip_on_board" objtype="geom" objname="tip" reftype="body" refname="board"/>
  </sensor>
</mujoco>
"""
    g_s = (
        0.0,
        P[1] - standoff * n[1] - L * sa,
        P[2] - standoff * n[2] - p.b1 - L * ca,
    )
    if off:  # level at the stand-off point: the CoM is `off` along world y from the centre
        g_s = (0.0, g_s[1] + off, g_s[2])
    return Scene(
        xml=xml,
        standoff_position=g_s,
        beta0=beta0,
        phi0=phi0,
        alpha0=alpha0,
        normal=n,
        contact_point=P,
        contact_position=g_c,
        standoff=standoff,
        physics=physics,
        tip_mass=m_tip,
        system_com=c,
        system_inertia=(jx, jy, jz),
        pivot_inertia=jx + m_tot * ((L * sa - off - c[1]) ** 2 + (p.b1 + L * ca - c[2]) ** 2),
    )


def _camera(g_c, P, azimuth_deg: float, elevation_deg: float) -> str:
    """``pos`` and ``xyaxes`` of a camera looking at the push from the ``+x`` side.

    ``azimuth_deg`` turns it towards the robot's side (``-y``), ``elevation_deg`` lifts it.
    """
    target = np.array([0.0, 0.5 * (g_c[1] + P[1]), 0.5 * (g_c[2] + P[2])])
    span = math.hypot(P[1] - g_c[1], P[2] - g_c[2]) + 0.8
    dist = span / (2 * math.tan(math.radians(20))) + 0.3
    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    pos = target + dist * np.array(
        [math.cos(el) * math.cos(az), -math.cos(el) * math.sin(az), math.sin(el)]
    )
    f = (target - pos) / np.linalg.norm(target - pos)
    x = np.cross(f, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(-f, x)
    return f'pos="{_vec(pos)}" xyaxes="{_vec(x)} {_vec(y)}"'


def _vec(v) -> str:
    return " ".join(_f(x) for x in v)


def _esc(s: str) -> str:
    return s.replace("&", "and").replace('"', "'").replace("<", "(").replace(">", ")")
