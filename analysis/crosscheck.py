"""`stickslip crosscheck`: one case run by the engine and by OpenSees, peaks side by side.

OpenSees (the optional `opensees` extra, imported only here and only when a cross-check
runs) models the same shear building in 2D: a node per floor and one for the base mat, all
at one point; each storey a zeroLength spring k_i in the horizontal direction; the
isolator a flatSliderBearing (flat) or singleFPBearing (pendulum, radius R) from the
ground to the base, carrying the whole weight W = m_t g as its axial force. Its friction is
Coulomb (FM1: mu_d) or VelDependent, mu(v) = mu_fast - (mu_fast - mu_slow) exp(-|v| /
transRate^-1), which is FM3 at delta = 1 with mu_slow = mu_s, mu_fast = mu_d and transRate =
1 / v_s (Stribeck decay when mu_s > mu_d, velocity strengthening when mu_s < mu_d). FM2's
jump from mu_s to mu_d at breakaway has no OpenSees friction model.

Damping: the engine's, exactly. The engine damps the storeys' deformation only, with the
classical modal damping matrix C_f of the fixed-base building; in the ground-relative
coordinates OpenSees integrates (base, floors) that is C = T^T C_f T, T = [-1 | I]. C is
symmetric with zero row sums (a rigid motion is not damped), so it is a network of linear
dashpots, c_ij = -C_ij between every pair of nodes i, j (Viscous materials on zeroLength
elements). Rayleigh or OpenSees' modalDamping would instead damp the modes of the whole
model (bearing's kInit included) or the sliding itself.

OpenSees regularises stick: the bearing is elastic with stiffness kInit until the friction
force is reached, so the base creeps by up to the stick displacement u_y = mu_rest W /
kInit in every stick phase (mu_rest: mu_d for Coulomb, mu_s for VelDependent). Settings
name u_y and the analysis steps per record step; Newmark's average acceleration rule, Newton
iterations to a displacement increment of 1e-10 m.
"""
from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass

import numpy as np

from .buildings import G, Building
from .errors import InputError
from .motions.records import Record
from .runs import LaunchReport, SimulationParams, simulate

INSTALL = "pip install '.[opensees]'"
SOURCE = "crosscheck"


@dataclass(frozen=True)
class Settings:
    """How OpenSees is run: the stick displacement u_y = mu_rest W / kInit (m) and the
    analysis steps per record step."""
    name: str
    stick_disp: float
    steps: int

    def kinit(self, mu_rest: float, weight: float) -> float:
        return mu_rest * weight / self.stick_disp


# usual: a stick displacement of 0.5 mm (the yield displacement commonly given to sliding
# bearings) at a quarter of El Centro's 0.02 s step; fine: where the peaks stop moving
# (u_y 1e-7 m: the paper's SDOF base displacement within 0.6 % of the engine's; 100 steps).
SETTINGS = {"usual": Settings("usual", 5e-4, 4), "fine": Settings("fine", 1e-7, 100)}


def parse_settings(text: str) -> list[Settings]:
    """--settings usual,fine or a custom STICK_DISP:STEPS such as 1e-6:20."""
    chosen = []
    for item in filter(None, (part.strip() for part in text.split(","))):
        if item in SETTINGS:
            chosen.append(SETTINGS[item])
            continue
        stick, colon, steps = item.partition(":")
        try:
            s = Settings(item, float(stick), int(steps))
        except ValueError:
            s = None
        if not colon or s is None or not (math.isfinite(s.stick_disp) and s.stick_disp > 0
                                          and s.steps >= 1):
            raise InputError(f"{item!r} is neither {' nor '.join(SETTINGS)} nor STICK_DISP:STEPS "
                             "(a stick displacement in m > 0 and whole analysis steps >= 1 per "
                             "record step, e.g. 1e-6:20)", source="--settings")
        chosen.append(s)
    if not chosen:
        raise InputError(f"{text!r} names no settings; use {', '.join(SETTINGS)} or "
                         "STICK_DISP:STEPS", source="--settings")
    return chosen


def friction_model(p: SimulationParams) -> tuple:
    """The OpenSees frictionModel (without its tag) of a validated case."""
    if p.model == "FM1":
        return ("Coulomb", p.mu_d)
    if p.model == "FM3" and p.delta == 1.0:
        return ("VelDependent", p.mu_s, p.mu_d, 1.0 / p.v_s)
    if p.model == "FM3":
        raise InputError(f"delta = {p.delta!r}: OpenSees' VelDependent friction is FM3 at "
                         "delta = 1 only", source="--delta")
    raise InputError(f"model = {p.model!r} has no OpenSees counterpart; cross-check FM1 "
                     "(Coulomb) or FM3 at delta = 1 (VelDependent)", source="--model")


def rest_friction(friction: tuple) -> float:
    """mu at zero sliding speed, which sets kInit: Coulomb's mu, VelDependent's muSlow."""
    return friction[1]


def dashpots(b: Building) -> list[tuple[int, int, float]]:
    """(i, j, c_ij): the dashpots between nodes i < j (0 the base, k floor k) whose network
    has the engine's damping matrix C = T^T C_f T in ground-relative coordinates."""
    T = np.hstack([-np.ones((b.n, 1)), np.eye(b.n)])
    C = T.T @ b.C_f @ T
    return [(i, j, -C[i, j]) for i in range(b.n + 1) for j in range(i + 1, b.n + 1)
            if C[i, j] != 0.0]


def _opensees():
    """openseespy.opensees, or one line on how to get it."""
    try:
        import openseespy.opensees as ops
    except ImportError:
        raise InputError(f"OpenSees is not installed; {INSTALL}", source=SOURCE) from None
    except RuntimeError as exc:  # openseespylinux raises it when a shared library is missing
        raise InputError(f"openseespy is installed but does not load ({exc}); its Linux "
                         "wheel needs the system's BLAS (Debian/Ubuntu: apt-get install "
                         "libblas3)", source=SOURCE) from None
    return ops


@dataclass(frozen=True)
class OpenSeesRun:
    settings: Settings
    kinit: float                 # N/m
    dt: float                    # s, the analysis step
    steps: int                   # over the record
    peaks: dict[str, float]      # as the engine names them; empty when it did not converge
    seconds: float               # building the model and the analysis
    failed_at: float | None      # s: where Newton did not converge even on tenth steps


def friction_text(friction: tuple) -> str:
    names = {"Coulomb": ("mu",), "VelDependent": ("muSlow", "muFast", "transRate")}[friction[0]]
    return " ".join([friction[0], *(f"{k}={v:.4g}" for k, v in zip(names, friction[1:]))])


def opensees_version() -> str:
    return _opensees().version()


def run_opensees(b: Building, acc: np.ndarray, dt: float, friction: tuple,
                 settings: Settings) -> OpenSeesRun:
    """The building on its isolator (a flat slider, or a friction pendulum of its radius)
    under the ground acceleration acc (m/s^2, sampled at dt, linear in between), the peaks
    read at every analysis step."""
    ops = _opensees()
    start = time.perf_counter()
    kinit = settings.kinit(rest_friction(friction), b.total_mass * G)
    _build(ops, b, friction, kinit)
    step = dt / settings.steps
    history, failed_at = _integrate(ops, b.n, acc, dt, settings.steps)
    peaks = {} if failed_at is not None else _peaks(*history)
    return OpenSeesRun(settings, kinit, step, (len(acc) - 1) * settings.steps, peaks,
                       time.perf_counter() - start, failed_at)


def _build(ops, b: Building, friction: tuple, kinit: float) -> None:
    """Nodes 0 (ground), 1 (base), 2.. (floors), all at the origin; horizontal DOFs free,
    the base's vertical DOF free on the bearing's axial spring and loaded by the weight."""
    ops.wipe()
    ops.model("basic", "-ndm", 2, "-ndf", 3)
    for node in range(b.n + 2):
        ops.node(node, 0.0, 0.0)
    ops.fix(0, 1, 1, 1)
    ops.fix(1, 0, 0, 1)
    for node, m in enumerate((b.base_mass, *b.masses), 1):
        if node > 1:
            ops.fix(node, 0, 1, 1)
        ops.mass(node, m, 0.0, 0.0)
    weight = b.total_mass * G
    ops.uniaxialMaterial("Elastic", 1, weight / 1e-6)  # axial: 1 um under the weight
    ops.uniaxialMaterial("Elastic", 2, 1.0)            # rotation, fixed at both ends
    ops.frictionModel(friction[0], 1, *friction[1:])
    bearing = ("flatSliderBearing", 1, 0, 1, 1) if b.isolator == "flat" else \
        ("singleFPBearing", 1, 0, 1, 1, b.radius)
    # local x (axial) up, local y along the ground's motion
    # The pendulum iterates on its normal force N (it takes the shear force's share qb u / R)
    # to an absolute tolerance, 1e-8 N by default: below the round-off of kInit u at a fine
    # kInit. A relative 1e-12 of the weight instead.
    ops.element(*bearing, kinit, "-P", 1, "-Mz", 2, "-orient", 0, 1, 0, -1, 0, 0,
                "-iter", 50, 1e-12 * weight)
    tag = 10
    links = [(i, i + 1, "Elastic", k) for i, k in enumerate(b.stiffnesses)]
    links += [(i, j, "Viscous", c) for i, j, c in dashpots(b)]
    for i, j, material, value in links:
        ops.uniaxialMaterial(material, tag, value, *((1.0,) if material == "Viscous" else ()))
        ops.element("zeroLength", tag, i + 1, j + 1, "-mat", tag, "-dir", 1)
        tag += 1
    ops.timeSeries("Constant", 1)
    ops.pattern("Plain", 1, 1)
    ops.load(1, 0.0, -weight, 0.0)
    _analysis(ops)
    ops.integrator("LoadControl", 1.0)
    ops.analysis("Static")
    if ops.analyze(1) != 0:
        raise RuntimeError("OpenSees could not apply the building's weight to the bearing")
    ops.loadConst("-time", 0.0)


def _analysis(ops) -> None:
    ops.wipeAnalysis()
    ops.constraints("Plain")
    ops.numberer("Plain")
    ops.system("BandGeneral")
    ops.test("NormDispIncr", 1e-10, 50)
    ops.algorithm("Newton")


def _integrate(ops, n: int, acc: np.ndarray, dt: float, per_sample: int):
    """Newmark steps over the record, per_sample of them per record step; a step Newton
    cannot close is retried as ten."""
    ops.logFile(os.devnull, "-noEcho")  # a failed Newton step is reported by us, once
    ops.timeSeries("Path", 2, "-dt", dt, "-values", *acc.tolist())
    ops.pattern("UniformExcitation", 2, 1, "-accel", 2)
    _analysis(ops)
    ops.integrator("Newmark", 0.5, 0.25)
    ops.analysis("Transient")
    step, steps = dt / per_sample, (len(acc) - 1) * per_sample
    disp = np.zeros((steps + 1, n + 1))   # base, then floors, relative to the ground
    top_acc = np.zeros(steps + 1)         # absolute
    top_acc[0] = acc[0]
    record_time = np.arange(len(acc)) * dt
    for s in range(1, steps + 1):
        if ops.analyze(1, step) != 0 and ops.analyze(10, step / 10) != 0:
            return (disp[:s], top_acc[:s]), ops.getTime()
        disp[s] = [ops.nodeDisp(node, 1) for node in range(1, n + 2)]
        top_acc[s] = ops.nodeAccel(n + 1, 1) + np.interp(ops.getTime(), record_time, acc)
    return (disp, top_acc), None


def _peaks(disp: np.ndarray, top_acc: np.ndarray) -> dict[str, float]:
    """The engine's peaks: floors relative to the base, the base relative to the ground."""
    floors = disp[:, 1:] - disp[:, :1]
    storeys = np.diff(disp, axis=1)
    none = disp.shape[1] == 1  # a rigid block: no floor peaks
    return {"base_disp_max": float(np.abs(disp[:, 0]).max()),
            "top_disp_max": math.nan if none else float(np.abs(floors[:, -1]).max()),
            "top_acc_max": math.nan if none else float(np.abs(top_acc).max()),
            "drift_max": math.nan if none else float(np.abs(storeys).max()),
            "base_disp_residual": float(disp[-1, 0])}


@dataclass(frozen=True)
class Crosscheck:
    params: SimulationParams     # validated
    building: Building
    record: Record               # as run: trimmed, unscaled
    friction: tuple              # the OpenSees frictionModel
    row: dict                    # the engine's results row: the case, pga_g, the peaks
    engine_seconds: float        # its launch with the kernel loaded
    opensees: list[OpenSeesRun]


def crosscheck(params: SimulationParams, settings: str) -> Crosscheck:
    """The case on the engine, then on OpenSees at each of the settings (parse_settings)."""
    params = params.validated()
    friction = friction_model(params)
    chosen = parse_settings(settings)
    _opensees()  # refused before anything runs when it is missing
    simulate([params])  # loads (or compiles) the kernel, so the launch timed next is the run
    launches: list[LaunchReport] = []
    done = simulate([params], progress=launches.append)
    b, record = done.buildings[0], done.records[0]
    acc = record.acc * params.scale
    runs = [run_opensees(b, acc, record.dt, friction, s) for s in chosen]
    return Crosscheck(params, b, record, friction, done.table.iloc[0].to_dict(),
                      launches[0].seconds, runs)
