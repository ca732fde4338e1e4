"""A study's buildings: one base building (a preset or a file) and the family around it.

Each building parameter of [building] (radius too: the building on a friction pendulum of
that radius) is a number (fixed), a list (a sweep: every value is a
complete study of its own inside the run, crossed with the other sweeps) or a distribution
(the forms of [friction], drawn in the same Latin hypercube as the friction parameters, one
value per record, level and friction sample, shared by its models). buildings.family_member
states the rule of each parameter.
"""
from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..buildings import (ISOLATORS, Building, base_ratio, family_member, fundamental_period,
                         load_building, paper_sdof)
from ..errors import InputError
from ..runs import Bound
from .sampling import Distribution
from .toml_table import Table, one_of

# parameter -> where it is physical (damping_ratio also below 1), in the order of the columns
BOUNDS = {"storeys": Bound(1.0, inclusive=True), "T": Bound(0.0),
          "damping_ratio": Bound(0.0, inclusive=True), "stiffness_factor": Bound(0.0),
          "mass_factor": Bound(0.0), "base_mass_ratio": Bound(0.0), "radius": Bound(0.0),
          "storey_height": Bound(0.0)}
PARAMETERS = tuple(BOUNDS)
ENGINE_PARAMETERS = PARAMETERS[:-1]  # storey_height only divides the drift
STOREY_RULES = ("T", "storeys", "damping_ratio", "stiffness_factor", "mass_factor",
                "base_mass_ratio")  # what a building without storeys (rigid-block) refuses
# The plan's columns of each simulation's building: its index in the study's list, then the
# values it ran with (T: the requested period, else the nominal building's own; period: the
# fundamental period as simulated, after stiffness_factor; radius: the pendulum's, NaN on a
# flat slider).
COLUMNS = ("building", "storeys", "T", "period", "damping_ratio", "stiffness_factor",
           "mass_factor", "base_mass_ratio", "radius", "storey_height")
SDOF = "paper-sdof"  # the preset whose T is its parameter

Value = float | tuple | Distribution  # fixed, a sweep, a distribution


@dataclass(frozen=True)
class Family:
    spec: str                       # the base building, for load_building
    values: dict[str, Value]        # the parameters given, by name
    isolator: str | None = None     # [building] isolator; None: the base's (a radius alone
    #                                 makes a pendulum)

    def kind(self, key: str) -> str | None:
        v = self.values.get(key)
        return None if v is None else ("sweep" if isinstance(v, tuple) else
                                       "distribution" if isinstance(v, Distribution) else "fixed")

    @property
    def swept(self) -> list[str]:
        """The swept parameters: the keys of every per-point table (a column each)."""
        return [k for k in PARAMETERS if self.kind(k) == "sweep"]

    @property
    def sampled(self) -> dict[str, Distribution]:
        return {k: self.values[k] for k in PARAMETERS if self.kind(k) == "distribution"}

    @property
    def has_storey_height(self) -> bool:
        return "storey_height" in self.values

    def points(self) -> list[dict]:
        """Every sweep point: swept parameter -> value, the sweeps crossed in column order
        (one point, {}, without a sweep)."""
        swept = self.swept
        return [dict(zip(swept, combo)) for combo in
                itertools.product(*(self.values[k] for k in swept))]

    @property
    def has_storeys(self) -> bool:
        return self.spec == SDOF or _base(self.spec).n > 0

    def member(self, params: dict) -> Building:
        """The building of one simulation's parameters (missing ones at their defaults)."""
        p = {k: v for k, v in params.items() if k in ENGINE_PARAMETERS}
        if "storeys" in p:
            p["storeys"] = int(p["storeys"])
        # paper-sdof is made at its T (the period rule then leaves it as it is)
        base = paper_sdof(p["T"]) if self.spec == SDOF else _base(self.spec)
        return family_member(base, isolator=self.isolator, **p)

    def __str__(self) -> str:
        """'paper-4story; T = [0.3, 0.6], stiffness_factor ~ lognormal(...)', for reports."""
        given = [f"{k} = {_show(self.values[k])}" if self.kind(k) != "distribution"
                 else f"{k} ~ {self.values[k]}" for k in PARAMETERS if k in self.values]
        return "; ".join([self.spec, *given])

    def describe_isolator(self) -> str:
        """'flat slider' or 'friction pendulum, radius (m) ...', for reports."""
        if "radius" in self.values:
            r = self.values["radius"]
            return ("friction pendulum, radius (m) "
                    + (str(r) if self.kind("radius") == "distribution" else _show(r)))
        base = paper_sdof(1.0) if self.spec == SDOF else _base(self.spec)
        return base.on(self.isolator, None, self.spec).describe_isolator()


def _show(v) -> str:
    return f"[{', '.join(f'{x:g}' for x in v)}]" if isinstance(v, tuple) else f"{v:g}"


@functools.lru_cache(maxsize=8)
def _base(spec: str) -> Building:
    """The base building of a spec (a file is read once)."""
    return load_building(spec)


# --- reading [building] ---------------------------------------------------------------------

KEYS = ("preset", "file", "isolator", *PARAMETERS)


def parse(t: Table, here: Path) -> Family:
    """The [building] table: a preset or a file, and the parameters of its family."""
    preset = t.get("preset", str, None)
    file = t.get("file", str, None)
    isolator = t.get("isolator", str, None, one_of(*ISOLATORS))
    values = {k: _value(t, k) for k in PARAMETERS if k in t.data}
    t.done()
    if (preset is None) == (file is None):
        raise InputError("give either preset (paper-4story, paper-sdof with T) or file "
                         "(a building TOML)", source=t.source)
    spec = str(here / file) if file is not None else preset
    if preset == "paper-sdof":
        if "T" not in values:
            raise InputError("preset = 'paper-sdof' needs T, the fixed-base period in s",
                             source=t.source)
        spec = SDOF  # each member is made at its own T
    try:
        base = paper_sdof(1.0) if spec == SDOF else load_building(spec)
    except InputError as exc:
        raise InputError(f"{'file' if file else 'preset'} = {(file or preset)!r}: "
                         f"{str(exc).split(': ', 1)[-1]}", source=t.source) from None
    if base.n == 0:
        for key in STOREY_RULES:
            if key in values:
                raise t.error(key, f"does not apply: {base.name} has no storeys")
    _check_isolator(isolator, values, base, t)
    family = Family(spec, values, isolator)
    _check_members(family, t)
    return family


def _check_isolator(isolator: str | None, values: dict, base: Building, t: Table) -> None:
    """A radius is a pendulum's; a pendulum needs one (given, or the base building's)."""
    if isolator == "flat" and "radius" in values:
        raise t.error("radius", "is given with isolator = 'flat'; a radius is the pendulum's")
    if isolator == "pendulum" and "radius" not in values and base.isolator != "pendulum":
        raise InputError("isolator = 'pendulum' needs radius (m): a number, a sweep or a "
                         "distribution", source=t.source)


def _value(t: Table, key: str) -> Value:
    raw = t.data[key]
    if isinstance(raw, list):
        items = t.numbers(key, _check(key))
        if key == "storeys":
            for i, x in enumerate(items):
                if not x.is_integer():
                    raise InputError(f"storeys[{i}] = {raw[i]!r} must be a whole number",
                                     source=t.source)
        if len(set(items)) != len(items):
            raise t.error(key, "lists a value twice")
        return items if len(items) > 1 else items[0]
    if isinstance(raw, dict):
        if key == "storeys":
            raise t.error(key, "cannot be a distribution: each storey count is a kernel of its "
                          "own; sweep it with a list, storeys = [1, 2, 4]")
        t.get(key, dict)
        dist = Distribution.from_table(raw, t.child(key))
        _require_physical(key, dist, t.child(key))
        return dist
    if key == "storeys":
        return float(t.get(key, int, check=_check(key)))
    return t.get(key, float, check=_check(key))


def _check(key: str):
    bound = BOUNDS[key]

    def check(x: float) -> str | None:
        if not bound.admits(x):
            return f"must be {bound}"
        if key == "damping_ratio" and x >= 1:
            return "must be below 1 (critical damping)"
        return None
    return check


def _require_physical(key: str, dist: Distribution, source: str) -> None:
    """Every value the distribution can draw physical (as friction's _require_physical)."""
    bound = BOUNDS[key]
    low, high = dist.support()
    if not (bound.admits(low) or (dist.kind != "fixed" and low == bound.least)):
        raise InputError(f"{dist} takes values down to {low:g}, and {key} must be {bound}; "
                         f"truncate it with lower = {bound.least:g}", source=source)
    if key == "damping_ratio" and high >= 1:
        raise InputError(f"{dist} takes values up to {high:g}, and damping_ratio must be "
                         "below 1 (critical damping); truncate it with upper = 0.5",
                         source=source)


def _check_members(family: Family, t: Table) -> None:
    """Every sweep point's building can be made (a distribution at its median): the storey
    rule and the sizes are checked here, before anything is read or run."""
    medians = {k: d.median() for k, d in family.sampled.items()}
    fixed = {k: v for k, v in family.values.items() if family.kind(k) == "fixed"}
    for point in family.points():
        params = {**fixed, **medians, **point}
        try:
            family.member(params)
        except InputError as exc:
            why = str(exc).split(": ", 1)[-1]
            if not why.startswith("storeys ="):  # a size the rules made: say which building
                why = ("the building at " + ", ".join(f"{k} = {v:g}" for k, v in params.items())
                       + f" has {why}")
            raise InputError(why, source=t.source) from None


def building_count(family: Family, draws: int) -> int:
    """The study's distinct buildings: one per draw and sweep point where an engine
    parameter is a distribution, else one per sweep point."""
    sampled = any(k in ENGINE_PARAMETERS for k in family.sampled)
    return (draws if sampled else 1) * len(family.points())


# --- the plan's buildings -------------------------------------------------------------------

def buildings(family: Family, draws: pd.DataFrame) -> tuple[list[Building], pd.DataFrame]:
    """The study's buildings and, per sweep point and draw (rows: point-major), the COLUMNS
    of its simulations. draws: one row per record, level and friction sample, holding the
    sampled building parameters."""
    fixed = {k: v for k, v in family.values.items() if family.kind(k) == "fixed"}
    engine_sampled = [k for k in family.sampled if k in ENGINE_PARAMETERS]
    n = len(draws)
    made, frames = [], []
    for point in family.points():
        params = {**fixed, **point}
        if engine_sampled:
            members = [family.member({**params, **row}) for row in
                       draws[engine_sampled].to_dict("records")]
            index = np.arange(len(made), len(made) + n)
        else:
            members = [family.member(params)]
            index = np.full(n, len(made))
        columns = _columns(members, params, draws)
        made += members
        frames.append(pd.DataFrame({"building": index, **{
            c: v if np.ndim(v) else np.full(n, v) for c, v in columns.items()}}))
    return made, pd.concat(frames, ignore_index=True)


def _columns(members: list[Building], params: dict, draws: pd.DataFrame) -> dict:
    """The COLUMNS after building: the values the members ran with."""
    def each(f):
        values = np.array([f(b) for b in members], dtype=float)
        return values if len(members) > 1 else values[0]

    def given(key, own):
        if key in draws.columns:
            return draws[key].to_numpy()
        return params.get(key, own)

    period = each(fundamental_period)
    stiffness = given("stiffness_factor", 1.0)
    nominal = period * np.sqrt(stiffness)  # the period at stiffness_factor 1
    return {"storeys": each(lambda b: b.n).astype(int) if len(members) > 1 else members[0].n,
            "T": given("T", nominal), "period": period, "damping_ratio": each(
                lambda b: b.damping_ratio), "stiffness_factor": stiffness,
            "mass_factor": given("mass_factor", 1.0), "base_mass_ratio": each(base_ratio),
            "radius": each(lambda b: b.radius if b.isolator == "pendulum" else math.nan),
            "storey_height": given("storey_height", math.nan)}

