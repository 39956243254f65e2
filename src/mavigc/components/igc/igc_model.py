"""The 15-state integrated guidance and control (IGC) model of the paper, section IV.

X_I = [u, w, q, theta, h, v, p, r, phi, x1, x2, de, de_dot, dr, dr_dot]   (eq. state13)
U_I = [elevator servo command, rudder servo command, thrust]                 [rad, rad, N]
Y_I = [q, theta, h, p, r, phi, x1]                                          (eq. yigc1)

Guidance states (Theorem I, eqs. x31, x41):  x1 = d (miss distance, m), x2 = d-dot (m/s),
    x1' = x2,    x2' = (N - 1) a_c,
    a_c = Va (psi-dot + beta-dot)                                            (eq. acc12)
    psi-dot  = (q sin phi + r cos phi) sec theta                             (eq. psieq)
    beta-dot = (p w - r u + g cos theta sin phi + Y_a / m) / Va              (eq. betaeq)
    Y_a = Qbar S C_y(beta, p, r, rudder)                                     (eqs. sforce1-2)
a_c is linearised about the trim by central finite differences of this nonlinear
expression in the 9 rigid-body states and the rudder deflection.

Servos (paper, elevator and rudder): delta / delta_cmd = 2367 / (s^2 + 72.22 s + 2367).

Everything is a deviation from the trim (the paper's tilde variables). SI units, radians.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from enum import IntEnum

import numpy as np

__all__ = [
    "XI",
    "UI",
    "YI",
    "X9",
    "SERVO_WN2",
    "SERVO_2ZWN",
    "GRAVITY",
    "SideForceModel",
    "TrimPoint",
    "IgcModel",
    "trim_point_from",
    "lateral_acceleration",
    "build_igc_model",
    "horizontal_crab",
    "course_rows",
    "kinematic_guidance",
    "with_airspeed_output",
    "range_scale",
]

GRAVITY = 9.80665  # m/s^2, standard gravity
SERVO_WN2 = 2367.0  # 1/s^2, paper: servo s^2 + 72.22 s + 2367
SERVO_2ZWN = 72.22  # 1/s, paper


class XI(IntEnum):
    """Slots of the 15-state IGC model X_I (eq. state13)."""

    U = 0
    W = 1
    Q = 2
    THETA = 3
    H = 4
    V = 5
    P = 6
    R = 7
    PHI = 8
    X1 = 9  # miss distance d [m]
    X2 = 10  # d-dot [m/s]
    DE = 11  # elevator servo position [rad]
    DE_DOT = 12  # elevator servo rate [rad/s]
    DR = 13  # rudder servo position [rad]
    DR_DOT = 14  # rudder servo rate [rad/s]


#: Slots of the paper's 9-state rigid-body model X (eq. Lintable1): the first nine of X_I.
X9 = IntEnum("X9", [(s.name, int(s)) for s in XI if s <= XI.PHI])


class UI(IntEnum):
    """Slots of U_I: servo commands and thrust."""

    ELEVATOR_CMD = 0  # rad
    RUDDER_CMD = 1  # rad
    THRUST = 2  # N


class YI(IntEnum):
    """Slots of the measured output Y_I (eq. yigc1)."""

    Q = 0  # rad/s
    THETA = 1  # rad
    H = 2  # m
    P = 3  # rad/s
    R = 4  # rad/s
    PHI = 5  # rad
    X1 = 6  # miss distance [m]


Y_FROM_X = (XI.Q, XI.THETA, XI.H, XI.P, XI.R, XI.PHI, XI.X1)


@dataclass(frozen=True)
class SideForceModel:
    """Side force Y_a = Qbar S C_y with C_y = Cy_beta beta + (b/2Va)(Cy_p p + Cy_r r) + Cy_dr dr.

    Used only when the plant does not provide its own side-force function. Defaults are
    placeholders of the right order for a 150 mm MAV (mass 53 g, S = 0.15 x 0.11 m^2);
    replace by the plant's coefficients (`side_force_fn` in build_igc_model).
    """

    mass: float = 0.053  # kg, paper Table I
    wing_area: float = 0.0165  # m^2, 0.15 m x 0.11 m (paper Table I)
    span: float = 0.15  # m, paper Table I
    air_density: float = 1.225  # kg/m^3, ISA sea level
    cy_beta: float = -0.35  # 1/rad, placeholder
    cy_p: float = 0.0  # 1/rad, placeholder
    cy_r: float = 0.25  # 1/rad, placeholder
    cy_dr: float = 0.15  # 1/rad, placeholder

    def side_accel(self, u, v, w, p, r, rudder):
        """Y_a / m [m/s^2] from body velocities [m/s], rates [rad/s], rudder [rad]."""
        va = np.sqrt(u * u + v * v + w * w)
        beta = np.arcsin(np.clip(v / va, -1.0, 1.0))
        qbar = 0.5 * self.air_density * va * va
        cy = (
            self.cy_beta * beta
            + self.cy_p * (0.5 * self.span / va) * p
            + self.cy_r * (0.5 * self.span / va) * r
            + self.cy_dr * rudder
        )
        return qbar * self.wing_area * cy / self.mass


@dataclass(frozen=True)
class TrimPoint:
    """The trim the IGC model is linearised about (SI, radians)."""

    airspeed: float  # m/s
    turn_rate: float  # rad/s
    climb_rate: float  # m/s
    u: float
    v: float
    w: float  # m/s body FRD
    p: float
    q: float
    r: float  # rad/s
    theta: float
    phi: float  # rad
    h: float = 0.0  # m
    elevator: float = 0.0  # rad (servo position)
    rudder: float = 0.0  # rad
    thrust: float = 0.0  # N
    on_limits: tuple = ()

    def x9(self) -> np.ndarray:
        """Trim state in X9 order."""
        x = np.zeros(9)
        x[X9.U], x[X9.W], x[X9.Q], x[X9.THETA], x[X9.H] = self.u, self.w, self.q, self.theta, self.h
        x[X9.V], x[X9.P], x[X9.R], x[X9.PHI] = self.v, self.p, self.r, self.phi
        return x

    def y_trim(self) -> np.ndarray:
        """Trim value of Y_I (x1 trim = 0 m)."""
        return np.array([self.q, self.theta, self.h, self.p, self.r, self.phi, 0.0])

    def u_trim(self) -> np.ndarray:
        """Trim value of U_I [rad, rad, N]."""
        return np.array([self.elevator, self.rudder, self.thrust])

    def to_dict(self) -> dict:
        """Plain dict (floats; on_limits as a list)."""
        return {k: (list(v) if isinstance(v, tuple) else float(v))
                for k, v in self.__dict__.items()}


def trim_point_from(trim, turn_rate: float | None = None, climb_rate: float | None = None):
    """Convert a `plant.trim.TrimResult` (or any object with its fields) to a TrimPoint."""
    h = 0.0
    x = getattr(trim, "x", None)
    if x is not None and len(x) > 4:
        h = float(x[4])
    tr = getattr(trim, "turn_rate", turn_rate)
    cr = getattr(trim, "climb_rate", climb_rate)
    return TrimPoint(
        airspeed=float(trim.airspeed),
        turn_rate=float(tr if tr is not None else 0.0),
        climb_rate=float(cr if cr is not None else 0.0),
        u=float(trim.u),
        v=float(trim.v),
        w=float(trim.w),
        p=float(trim.p),
        q=float(trim.q),
        r=float(trim.r),
        theta=float(trim.theta),
        phi=float(trim.phi),
        h=h,
        elevator=float(trim.elevator),
        rudder=float(trim.rudder),
        thrust=float(trim.thrust),
        on_limits=tuple(getattr(trim, "on_limits", ()) or ()),
    )


SideForceFn = Callable[[np.ndarray, float], float]  # (x9, rudder [rad]) -> Y_a/m [m/s^2]


def lateral_acceleration(x9: np.ndarray, rudder: float, side_accel: SideForceFn) -> float:
    """a_c = Va (psi-dot + beta-dot) [m/s^2] (eqs. acc12, psieq, betaeq).

    x9: rigid-body state (total values, X9 order); rudder: servo position [rad];
    side_accel(x9, rudder): Y_a / m [m/s^2].
    """
    u, w, q, th = x9[X9.U], x9[X9.W], x9[X9.Q], x9[X9.THETA]
    v, p, r, ph = x9[X9.V], x9[X9.P], x9[X9.R], x9[X9.PHI]
    va = np.sqrt(u * u + v * v + w * w)
    psi_dot = (q * np.sin(ph) + r * np.cos(ph)) / np.cos(th)
    beta_dot = (p * w - r * u + GRAVITY * np.cos(th) * np.sin(ph) + side_accel(x9, rudder)) / va
    return float(va * (psi_dot + beta_dot))


@dataclass(frozen=True)
class IgcModel:
    """Continuous linear IGC model dX_I/dt = A X_I + B U_I, Y_I = C X_I (deviations)."""

    A: np.ndarray  # 15x15
    B: np.ndarray  # 15x3
    C: np.ndarray  # 7x15
    trim: TrimPoint
    nav_constant: float
    ac_row: np.ndarray = field(repr=False)  # d a_c / d [x9, rudder] (10,)
    guidance_sign: float = -1.0
    states: tuple = tuple(s.name.lower() for s in XI)
    inputs: tuple = ("elevator_cmd", "rudder_cmd", "thrust")
    outputs: tuple = ("q", "theta", "h", "p", "r", "phi", "x1")
    #: "theorem1": x1' = x2, x2' = sigma (N - 1) a_c (the paper's chain); "kinematic": the
    #: loop that flies, x1 = the range-scaled miss distance (see kinematic_guidance)
    guidance: str = "theorem1"
    guidance_range: float = float("nan")  # r_a of the kinematic row [m]
    reference_range: float = float("nan")  # r0 of the range scaling [m]
    chi_source: str = "course"  # "course" (GPS) or "heading" (paper: chi ~ psi)
    #: linear course rate chi' = course_x X_I + course_u U_I [rad/s] (still air)
    course_x: np.ndarray | None = field(default=None, repr=False)
    course_u: np.ndarray | None = field(default=None, repr=False)


def _default_side_accel(model: SideForceModel) -> SideForceFn:
    def f(x9, rudder):
        return model.side_accel(x9[X9.U], x9[X9.V], x9[X9.W], x9[X9.P], x9[X9.R], rudder)

    return f


def build_igc_model(
    A9: np.ndarray,
    B9: np.ndarray,
    trim: TrimPoint,
    nav_constant: float = 3.0,
    side_accel: SideForceFn | None = None,
    servo_wn2: float = SERVO_WN2,
    servo_2zwn: float = SERVO_2ZWN,
    fd_step: float = 1e-6,
    guidance_sign: float = -1.0,
) -> IgcModel:
    """Augment the 9-state plant (A9 9x9, B9 9x3 on [elevator, rudder, thrust]) to X_I.

    nav_constant: N of the PPN law (paper N = 3). side_accel: Y_a/m as a function of
    (x9 total, rudder [rad]); default the placeholder `SideForceModel()`.
    guidance_sign: sigma in x2' = sigma (N - 1) a_c. +1 is Theorem I as printed; -1 (default)
    is the sign of the physical kinematics with the project's conventions (d = r_a sin rho > 0
    with the waypoint to the right, a_c > 0 turning right): d' = -r_a a_c / Va, so a right
    turn reduces d. Theorem I's d'' = (N - 1) a_c holds along PPN trajectories (where d'' > 0
    while d decays like r_a^N); used as a plant for feedback design with sigma = +1 the
    synthesised gain banks away from the waypoint (see README, "Guidance sign").
    """
    A9 = np.asarray(A9, float)
    B9 = np.asarray(B9, float)
    if A9.shape != (9, 9) or B9.shape != (9, 3):
        raise ValueError(f"plant model must be A 9x9, B 9x3; got {A9.shape}, {B9.shape}")
    if side_accel is None:
        side_accel = _default_side_accel(SideForceModel())
    x0 = trim.x9()
    d0 = trim.rudder
    grad = np.zeros(10)
    for i in range(10):
        h = fd_step * max(1.0, abs(x0[i] if i < 9 else d0))
        xp, xm = x0.copy(), x0.copy()
        dp, dm = d0, d0
        if i < 9:
            xp[i] += h
            xm[i] -= h
        else:
            dp += h
            dm -= h
        ap = lateral_acceleration(xp, dp, side_accel)
        am = lateral_acceleration(xm, dm, side_accel)
        grad[i] = (ap - am) / (2 * h)
    if guidance_sign not in (1.0, -1.0):
        raise ValueError(f"guidance_sign must be +1 or -1, got {guidance_sign}")
    n1 = guidance_sign * (nav_constant - 1.0)
    A = np.zeros((15, 15))
    B = np.zeros((15, 3))
    A[:9, :9] = A9
    A[:9, XI.DE] = B9[:, 0]
    A[:9, XI.DR] = B9[:, 1]
    B[:9, UI.THRUST] = B9[:, 2]
    A[XI.X1, XI.X2] = 1.0
    A[XI.X2, :9] = n1 * grad[:9]
    A[XI.X2, XI.DR] = n1 * grad[9]
    for pos, rate, cmd in ((XI.DE, XI.DE_DOT, UI.ELEVATOR_CMD), (XI.DR, XI.DR_DOT, UI.RUDDER_CMD)):
        A[pos, rate] = 1.0
        A[rate, pos] = -servo_wn2
        A[rate, rate] = -servo_2zwn
        B[rate, cmd] = servo_wn2
    C = np.zeros((7, 15))
    for i, s in enumerate(Y_FROM_X):
        C[i, s] = 1.0
    return IgcModel(A=A, B=B, C=C, trim=trim, nav_constant=nav_constant, ac_row=grad,
                    guidance_sign=guidance_sign)


# ---------------------------------------------------------------------------------------
# The loop that flies: physical guidance kinematics (range-scaled miss distance)
# ---------------------------------------------------------------------------------------

def horizontal_crab(u, v, w, phi, theta):
    """chi - psi [rad]: direction of the body velocity (u, v, w) [m/s] in the horizontal
    plane relative to the heading, for bank phi and pitch theta [rad] (3-2-1 Euler)."""
    hx = np.cos(theta) * u + np.sin(phi) * np.sin(theta) * v + np.cos(phi) * np.sin(theta) * w
    hy = np.cos(phi) * v - np.sin(phi) * w
    return float(np.arctan2(hy, hx))


def _grad(f, x0, step=1e-6):
    g = np.zeros(len(x0))
    for i in range(len(x0)):
        h = step * max(1.0, abs(x0[i]))
        xp, xm = np.array(x0, float), np.array(x0, float)
        xp[i] += h
        xm[i] -= h
        g[i] = (f(xp) - f(xm)) / (2 * h)
    return g


def course_rows(A: np.ndarray, B: np.ndarray, trim: TrimPoint):
    """Linear rows of the course rate and of the crab angle about `trim` (still air, so the
    velocity relative to the ground is the one relative to the air).

    chi = psi + c(u, v, w, phi, theta) with c = `horizontal_crab`, so
    chi' = psi' + grad c . (u', v', w', phi', theta'), psi' = (q sin phi + r cos phi) sec theta
    (eq. psieq); the derivatives are the rows of the 15-state model (servo positions
    included, thrust through B). Returns (chi_x 15, chi_u 3, psi_x 15, crab_x 15): chi' =
    chi_x X + chi_u U, psi' = psi_x X, crab deviation = crab_x X."""
    x0 = trim.x9()
    sl = (XI.U, XI.V, XI.W, XI.PHI, XI.THETA)

    def crab(z):
        return horizontal_crab(z[0], z[1], z[2], z[3], z[4])

    gc = _grad(crab, [x0[X9.U], x0[X9.V], x0[X9.W], x0[X9.PHI], x0[X9.THETA]])

    def psidot(z):  # z = q, r, phi, theta
        return (z[0] * np.sin(z[2]) + z[1] * np.cos(z[2])) / np.cos(z[3])

    gp = _grad(psidot, [x0[X9.Q], x0[X9.R], x0[X9.PHI], x0[X9.THETA]])
    psi_x = np.zeros(15)
    for k, s in enumerate((XI.Q, XI.R, XI.PHI, XI.THETA)):
        psi_x[s] = gp[k]
    chi_x = psi_x.copy()
    chi_u = np.zeros(3)
    crab_x = np.zeros(15)
    for k, s in enumerate(sl):
        chi_x += gc[k] * A[s]
        chi_u += gc[k] * B[s]
        crab_x[s] = gc[k]
    return chi_x, chi_u, psi_x, crab_x


def range_scale(r_a: float, r0: float) -> float:
    """The law's range scaling s = (r0 / max(r_a, r0))^2 of the miss distance: k1 d s /
    ... = a_c with k1 = N Va^2 / r0^2 is PN's N Va^2 d / r_a^2 (eq. gdlawf) beyond r0,
    and PN's gain held at its r0 value inside r0 (it would grow without bound)."""
    return (r0 / max(r_a, r0)) ** 2


def kinematic_guidance(model: IgcModel, range_m: float, reference_range: float,
                       chi_source: str = "course") -> IgcModel:
    """The IGC model with the guidance chain of the loop that flies, at range r = range_m.

    x1 = y = s(r) d (the miss distance d = r_a sin rho scaled by `range_scale`, what the law
    multiplies by F's d column). Small-rho kinematics, r_a' = -Va:
      course (rho from the GPS course):   d' = -r_a chi'
      heading (paper, chi ~ psi):         d' = -r_a psi' - Va c   (c = chi - psi, the crab)
    and y' = s d' + s' d with s' = 2 s Va / r_a beyond r0 (0 inside). x2 is not part of this
    chain: kept as a slot (so the 15-state layout, gain files and mode tables stay), it is
    decoupled (pole -1 1/s, neither driven nor measured)."""
    if chi_source not in ("course", "heading"):
        raise ValueError(f"chi_source must be 'course' or 'heading', got {chi_source!r}")
    A = model.A.copy()
    B = model.B.copy()
    chi_x, chi_u, psi_x, crab_x = course_rows(model.A, model.B, model.trim)
    va = model.trim.airspeed
    r, r0 = float(range_m), float(reference_range)
    s = range_scale(r, r0)
    if chi_source == "course":
        row_x, row_u = -r * s * chi_x, -r * s * chi_u
    else:
        row_x, row_u = -s * (r * psi_x + va * crab_x), np.zeros(3)
    A[XI.X1] = row_x
    B[XI.X1] = row_u
    if r > r0:
        A[XI.X1, XI.X1] += 2.0 * va / r
    A[XI.X2] = 0.0
    A[:, XI.X2] = 0.0
    A[XI.X2, XI.X2] = -1.0
    B[XI.X2] = 0.0
    return replace(model, A=A, B=B, guidance="kinematic", guidance_range=r,
                   reference_range=r0, chi_source=chi_source, course_x=chi_x,
                   course_u=chi_u)


def with_airspeed_output(model: IgcModel) -> IgcModel:
    """Y_I extended by an eighth measured output, the airspeed deviation
    (u0 u + v0 v + w0 w) / Va0 [m/s] (still air) - a departure from the paper's seven."""
    if "va" in model.outputs:
        return model
    t = model.trim
    row = np.zeros(15)
    va = np.sqrt(t.u**2 + t.v**2 + t.w**2)
    row[XI.U], row[XI.V], row[XI.W] = t.u / va, t.v / va, t.w / va
    return replace(model, C=np.vstack([model.C, row]), outputs=(*model.outputs, "va"))
