"""Shear buildings on a sliding base mat: masses, stiffnesses, classical modal damping, and
the isolator under the mat: a flat slider, or a friction pendulum of radius R whose curved
surface adds the restoring force W / R u_b (W = m_t g, the weight the friction carries).

Floor displacements are relative to the base mat, lists bottom storey first, SI units.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from kernels.modal import phase_systems

from .errors import InputError, read_text

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

G = 9.81  # m/s^2, the paper's value
ISOLATORS = ("flat", "pendulum")


@dataclass(frozen=True)
class Building:
    name: str
    masses: tuple[float, ...]        # storey masses m_1..m_N (kg)
    stiffnesses: tuple[float, ...]   # storey stiffnesses k_1..k_N (N/m)
    base_mass: float                 # m_b (kg)
    damping_ratio: float = 0.05      # in every fixed-base mode
    isolator: str = "flat"           # "flat" slider or friction "pendulum"
    radius: float = math.inf         # m: the pendulum's surface radius (flat: none)

    def __post_init__(self):
        src = self.name
        check_isolator(self.isolator, self.radius, src)
        if len(self.masses) != len(self.stiffnesses):
            raise InputError(f"masses has {len(self.masses)} entries but stiffnesses has "
                             f"{len(self.stiffnesses)}", source=src)
        for field, values in (("masses", self.masses), ("stiffnesses", self.stiffnesses)):
            for i, v in enumerate(values):
                if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                    raise InputError(f"{field}[{i}] = {v!r} must be a positive number", source=src)
        if not (math.isfinite(self.base_mass) and self.base_mass > 0):
            raise InputError(f"base_mass = {self.base_mass!r} must be a positive number", source=src)
        if not (0.0 <= self.damping_ratio < 1.0):
            raise InputError(f"damping_ratio = {self.damping_ratio!r} must be in [0, 1)", source=src)

    @property
    def n(self) -> int:
        return len(self.masses)

    @property
    def total_mass(self) -> float:
        """m_t: base plus storeys; the normal force is m_t g."""
        return self.base_mass + sum(self.masses)

    @property
    def restoring_stiffness(self) -> float:
        """k_p = W / R (N/m) of a pendulum, 0 on a flat slider."""
        return self.total_mass * G / self.radius if self.isolator == "pendulum" else 0.0

    def on(self, isolator: str | None, radius: float | None, source: str) -> "Building":
        """The building on another isolator: a radius alone means a pendulum; an isolator
        alone keeps the building's radius (a pendulum needs one)."""
        if isolator is None and radius is None:
            return self
        isolator = "pendulum" if isolator is None else isolator
        if radius is None:
            radius = self.radius if isolator == "pendulum" else math.inf
        if isolator == "pendulum" and radius == math.inf:
            raise InputError(f"isolator = 'pendulum' needs a radius ({self.name} has none)",
                             source=source)
        check_isolator(isolator, radius, source)
        return replace(self, isolator=isolator, radius=radius)

    def describe_isolator(self) -> str:
        return "flat slider" if self.isolator == "flat" else f"friction pendulum R={self.radius:g} m"

    @property
    def M_f(self) -> np.ndarray:
        return np.diag(np.asarray(self.masses, dtype=float))

    @property
    def K_f(self) -> np.ndarray:
        """Shear-building stiffness: storey i joins floor i-1 (the base for i = 1) to floor i."""
        k = np.asarray(self.stiffnesses, dtype=float)
        n = self.n
        K = np.zeros((n, n))
        for i in range(n):
            K[i, i] += k[i]
            if i + 1 < n:
                K[i, i] += k[i + 1]
                K[i, i + 1] = K[i + 1, i] = -k[i + 1]
        return K

    def modes(self) -> tuple[np.ndarray, np.ndarray]:
        """Fixed-base circular frequencies (ascending) and mass-normalised mode shapes."""
        from scipy.linalg import eigh
        w2, phi = eigh(self.K_f, self.M_f)
        return np.sqrt(w2), phi

    @property
    def C_f(self) -> np.ndarray:
        """Classical modal damping: C = M Phi diag(2 zeta omega) Phi^T M (Phi^T M Phi = I)."""
        if self.n == 0:
            return np.zeros((0, 0))
        w, phi = self.modes()
        M = self.M_f
        return M @ phi @ np.diag(2.0 * self.damping_ratio * w) @ phi.T @ M


def check_isolator(isolator, radius, source: str) -> None:
    """'flat' with no radius, or 'pendulum' with a finite radius > 0 (m); else InputError."""
    if isolator not in ISOLATORS:
        raise InputError(f"isolator = {isolator!r} is not known; use {' or '.join(ISOLATORS)}",
                         source=source)
    if isinstance(radius, bool) or not isinstance(radius, (int, float)):
        raise InputError(f"radius = {radius!r} is not a number", source=source)
    if isolator == "pendulum" and not (math.isfinite(radius) and radius > 0):
        raise InputError(f"radius = {radius!r} must be a finite number > 0 (m) for a pendulum",
                         source=source)
    if isolator == "flat" and radius != math.inf:
        raise InputError(f"radius = {radius!r} is given with isolator = 'flat'; a radius is "
                         "the pendulum's", source=source)


PAPER_BASE_MASS = 470.0  # kg, as the paper states it


def paper_4story(base_mass: float = PAPER_BASE_MASS) -> Building:
    """Yang et al. (1990) as used in the paper: base 470 kg, four storeys of 350.2 kg, 573.6 kN/m."""
    name = "paper-4story" if base_mass == PAPER_BASE_MASS else f"paper-4story:m_b={base_mass:g}"
    return Building(name, (350.2,) * 4, (573.6e3,) * 4, base_mass, 0.05)


def paper_sdof(period: float) -> Building:
    """The paper's SDOF: equal 25 000 kg base and storey, k from the fixed-base period T."""
    if not (math.isfinite(period) and period > 0):
        raise InputError(f"T = {period!r} must be a positive period in seconds", source="paper-sdof")
    m = 25_000.0
    omega = 2.0 * math.pi / period
    k = m * omega * omega  # inf past 1e308, not OverflowError as ** raises
    if not 0 < k < math.inf:
        raise InputError(f"T = {period!r} s makes the storey stiffness {k:g} N/m, which a "
                         "float cannot hold; give a period in seconds", source="paper-sdof")
    return Building(f"paper-sdof:T={period:g}", (m,), (k,), m, 0.05)


def rigid_block(mass: float = 1000.0) -> Building:
    """No superstructure: a block sliding on the ground (N = 0)."""
    return Building(f"rigid-block:m={mass:g}", (), (), mass, 0.05)


PRESETS = ("paper-4story[:m_b=<base mass kg>]", "paper-sdof:T=<period s>", "rigid-block[:m=<mass kg>]")
# every preset also takes R=<radius m>: the building on a friction pendulum
# preset -> how it is made, its one parameter, and whether that must be given
_PRESETS = {"paper-4story": (paper_4story, "m_b", False), "paper-sdof": (paper_sdof, "T", True),
            "rigid-block": (rigid_block, "m", False)}


def _preset(spec: str) -> Building:
    name, _, arg = spec.partition(":")
    if name not in _PRESETS:
        raise InputError(f"unknown building {spec!r}; presets are {', '.join(PRESETS)}, "
                         "or give a building TOML file", source="--building")
    make, key, needed = _PRESETS[name]
    usage = PRESETS[list(_PRESETS).index(name)]
    params = {}
    for item in filter(None, arg.split(",")):
        given, eq, value = item.partition("=")
        try:
            params[given.strip()] = float(value)
        except ValueError:
            raise InputError(f"parameter {item!r} of building {spec!r} is not KEY=NUMBER",
                             source="--building") from None
    other = sorted(set(params) - {key, "R"})
    if other:
        raise InputError(f"building {spec!r}: {name} takes {key} and R only, not {other[0]!r} "
                         f"({usage}, R=<radius m> for a pendulum)", source="--building")
    if needed and key not in params:
        raise InputError(f"building {spec!r} needs {key} ({usage})", source="--building")
    building = make(params[key]) if key in params else make()
    if "R" not in params:
        return building
    if not (math.isfinite(params["R"]) and params["R"] > 0):
        raise InputError(f"building {spec!r}: R = {params['R']!r} must be a finite radius > 0 "
                         "(m)", source="--building")
    return replace(building, name=f"{building.name}{':' if ':' not in building.name else ','}"
                   f"R={params['R']:g}", isolator="pendulum", radius=params["R"])


def _from_toml(path: Path) -> Building:
    try:
        data = tomllib.loads(read_text(path))
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"not valid TOML: {exc}", source=str(path)) from None
    known = {"masses", "stiffnesses", "base_mass", "damping_ratio", "name", "isolator", "radius"}
    unknown = sorted(set(data) - known)
    if unknown:
        raise InputError(f"unknown key {unknown[0]!r} (known: {', '.join(sorted(known))})",
                         source=str(path))
    for key in ("masses", "stiffnesses", "base_mass"):
        if key not in data:
            raise InputError(f"missing key {key!r}", source=str(path))
    for key in ("masses", "stiffnesses"):
        if not isinstance(data[key], list):
            raise InputError(f"{key} = {data[key]!r} must be a list of numbers", source=str(path))
        for i, v in enumerate(data[key]):
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise InputError(f"{key}[{i}] = {v!r} is not a number", source=str(path))
    for key in ("base_mass", "damping_ratio", "radius"):
        v = data.get(key, 0.05)
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise InputError(f"{key} = {v!r} is not a number", source=str(path))
    # a radius alone means a pendulum, as R= in a preset does
    isolator = data.get("isolator", "pendulum" if "radius" in data else "flat")
    try:
        return Building(str(data.get("name", path.stem)), tuple(float(v) for v in data["masses"]),
                        tuple(float(v) for v in data["stiffnesses"]), float(data["base_mass"]),
                        float(data.get("damping_ratio", 0.05)), isolator,
                        float(data.get("radius", math.inf)))
    except InputError as exc:
        raise InputError(str(exc).split(": ", 1)[-1], source=str(path)) from None


def load_building(spec: str) -> Building:
    """A preset name (``paper-4story``, ``paper-sdof:T=0.5``, ``rigid-block``) or a TOML path."""
    path = Path(spec)
    if spec.endswith(".toml") or path.is_file():
        if not path.is_file():
            raise InputError(f"building file {spec!r} does not exist", source="--building")
        return _from_toml(path)
    return _preset(spec)


def engine_systems(b: Building):
    """The engine's stick and slip phase systems of a building. A building whose modes are
    overdamped in a phase (a base mass of 1e-300 kg, say) cannot be integrated: bad input."""
    try:
        return phase_systems(b.M_f, b.K_f, b.C_f, b.base_mass, b.restoring_stiffness)
    except ValueError as exc:
        raise InputError(str(exc), source=b.name) from None


def fundamental_period(b: Building) -> float:
    """T_1 = 2 pi / omega_1 of the fixed-base building (nan without storeys)."""
    return 2.0 * math.pi / b.modes()[0][0] if b.n else math.nan


def base_ratio(b: Building) -> float:
    """m_b over the storeys' total mass (nan without storeys)."""
    return b.base_mass / sum(b.masses) if b.n else math.nan


PERIOD_RTOL = 1e-12  # a building this close to the requested T is left as it is


def family_member(base: Building, *, storeys: int | None = None, mass_factor: float = 1.0,
                  base_mass_ratio: float | None = None, T: float | None = None,
                  stiffness_factor: float = 1.0, damping_ratio: float | None = None,
                  isolator: str | None = None, radius: float | None = None) -> Building:
    """A building of the family around `base`, the rules applied in this order:

    storeys           a building whose storeys are all alike has its storey repeated (the
                      paper's 4-storey and single-storey buildings); another count of a
                      building whose storeys differ has no rule and is refused;
    mass_factor       every storey mass times it;
    base_mass_ratio   m_b = it x the storeys' total mass; left out, the base keeps its ratio
                      to the storeys' total mass (so it follows storeys and mass_factor);
    T                 every storey stiffness times (T_1 / T)^2, which makes the fixed-base
                      fundamental period T (the eigenvalue problem is linear in K);
    stiffness_factor  every storey stiffness times it, after T: T is the period of the
                      nominal building, a factor f gives T / sqrt(f);
    damping_ratio     in every fixed-base mode;
    isolator, radius  the building on that isolator (Building.on: a radius alone is a
                      pendulum's); left out, a member keeps the base's isolator, and a
                      pendulum's restoring stiffness W / R follows the member's mass.
    Left at their defaults, the rules return `base` itself, bit for bit."""
    b, changed = base, []
    if storeys is not None and storeys != base.n:
        if base.n == 0 or len(set(base.masses)) > 1 or len(set(base.stiffnesses)) > 1:
            raise InputError(f"storeys = {storeys!r}: {base.name} has no rule for another "
                             "storey count (only a building whose storeys are all alike is "
                             "repeated)", source=base.name)
        ratio = base_ratio(base)
        b = replace(b, masses=b.masses[:1] * storeys, stiffnesses=b.stiffnesses[:1] * storeys,
                    base_mass=ratio * b.masses[0] * storeys)
        changed.append(f"storeys={storeys}")
    if mass_factor != 1.0:
        ratio = base_ratio(b)
        masses = tuple(m * mass_factor for m in b.masses)
        b = replace(b, masses=masses, base_mass=ratio * sum(masses))
        changed.append(f"mass_factor={mass_factor:g}")
    if base_mass_ratio is not None and base_mass_ratio != base_ratio(b):
        b = replace(b, base_mass=base_mass_ratio * sum(b.masses))
        changed.append(f"base_mass_ratio={base_mass_ratio:g}")
    if T is not None and abs(fundamental_period(b) / T - 1.0) > PERIOD_RTOL:
        scale = (fundamental_period(b) / T) ** 2
        b = replace(b, stiffnesses=tuple(k * scale for k in b.stiffnesses))
        changed.append(f"T={T:g}")
    if stiffness_factor != 1.0:
        b = replace(b, stiffnesses=tuple(k * stiffness_factor for k in b.stiffnesses))
        changed.append(f"stiffness_factor={stiffness_factor:g}")
    if damping_ratio is not None and damping_ratio != b.damping_ratio:
        b = replace(b, damping_ratio=damping_ratio)
        changed.append(f"damping_ratio={damping_ratio:g}")
    if (isolator or b.isolator, b.radius if radius is None else radius) != (b.isolator, b.radius):
        b = b.on(isolator, radius, base.name)
        changed.append(f"R={b.radius:g}" if b.isolator == "pendulum" else "flat")
    return replace(b, name=f"{base.name} [{', '.join(changed)}]") if changed else base
