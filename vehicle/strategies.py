"""Energy-management strategies, looked up by name.

A strategy says which machine the car uses, whether the battery is modelled (its current
limits, SoC and the deratings of seed 4.3.1), whether the car may drive on the rear machine
alone, and how the clutch behaves when braking electrically. The compiled kernel reads
these capabilities per configuration (``Configs.use_p4`` ...), never a strategy's name or
code, so strategies with different capabilities run side by side in one batch, and adding
one that combines the kernel's laws differently is adding an entry here
(:func:`register`). A strategy that needs a new law (the chapter-5 braking split, a
prescribed optimal split) adds that law to ``vehicle.kernel.ems`` and a capability here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from p4base.specio import SpecError

__all__ = ["CAPABILITIES", "STRATEGIES", "Strategy", "config_fields", "get", "register"]

# the Configs fields a strategy sets (the kernel reads these, never a name)
CAPABILITIES = ("use_p4", "use_p1f", "battery_model", "electric_drive", "split_law")


@dataclass(frozen=True)
class Strategy:
    """What the kernel may do under a strategy (its capabilities)."""

    name: str
    description: str
    use_p4: bool = False  # the rear machine (P4) is in the car and used
    use_p1f: bool = False  # the belt starter-generator on the engine (P1f) is used
    battery_model: bool = False  # SoC, battery limits, deratings, envelope at the battery voltage
    electric_drive: bool = False  # pure electric on the P4 below V_max,PE (seed 4.3.2)
    clutch_open_braking: bool | None = None  # forced when braking electrically; None: from the spec
    split_law: int = 0  # the P4 with the engine running: 0 never, 1 ECMS, 2 prescribed per step (vehicle.optimal)

    def config_fields(self) -> dict:
        """The ``Configs`` fields this strategy sets (floats, as the kernel reads them)."""
        return {k: float(getattr(self, k)) for k in CAPABILITIES}


STRATEGIES: dict[str, Strategy] = {}


def register(strategy: Strategy) -> Strategy:
    """Add a strategy to the registry (its name must be new)."""
    if strategy.name in STRATEGIES:
        raise ValueError(f"strategy {strategy.name!r} is registered already")
    STRATEGIES[strategy.name] = strategy
    return strategy


def get(name: str) -> Strategy:
    """The registered strategy of that name; :class:`SpecError` naming the allowed ones."""
    try:
        return STRATEGIES[name]
    except (KeyError, TypeError):
        raise SpecError(f"strategy = {name!r}: allowed {', '.join(STRATEGIES)}") from None


def config_fields(names, n: int, clutch_open_braking) -> dict:
    """``Configs`` fields for ``n`` configurations with strategy ``names`` (one name, or one
    per configuration); ``clutch_open_braking`` (scalar or per configuration) is replaced
    where a strategy forces it."""
    names = [names] * n if isinstance(names, str) else list(names)
    if len(names) != n:
        raise SpecError(f"strategy: {len(names)} names for {n} configurations")
    strategies = [get(s) for s in names]
    out = {k: np.array([s.config_fields()[k] for s in strategies]) for k in CAPABILITIES}
    clutch = np.broadcast_to(np.asarray(clutch_open_braking, float), (n,)).copy()
    for i, s in enumerate(strategies):
        if s.clutch_open_braking is not None:
            clutch[i] = float(s.clutch_open_braking)
    out["clutch_open_braking"] = clutch
    return out


register(Strategy("conventional", "The engine alone; no electric machine is used (the reference car)."))
register(Strategy(
    "p4_regen",
    "Regenerative braking first on the rear machine, the engine drives (seed 2.3); the clutch "
    "opens when braking electrically if the spec says so.",
    use_p4=True,
))  # fmt: skip
register(Strategy(
    "p1f_regen", "Regenerative braking first on the belt starter-generator (P1f, seed 2.3), the engine drives.",
    use_p1f=True,
))  # fmt: skip
register(Strategy(
    "simple_hybrid",
    "The seed's Simple Hybrid (4.3.2): regeneration first, pure electric below V_max,PE with the "
    "clutch open, the engine alone otherwise, start and stop; battery limits and deratings (4.3.1).",
    use_p4=True, battery_model=True, electric_drive=True, clutch_open_braking=True,
))  # fmt: skip

register(Strategy(
    "ecms",
    "Equivalent consumption minimisation (vehicle.optimal): each step the mode and P4 torque that minimise fuel + "
    "s P_dc / LHV (ECMS_CANDIDATES torques), regeneration first when braking, start and stop; battery limits and "
    "deratings as the Simple Hybrid. s (Configs.ecms_s) is tuned per cycle for charge sustenance.",
    use_p4=True, battery_model=True, clutch_open_braking=True, split_law=1,
))  # fmt: skip
register(Strategy(
    "prescribed",
    "The mode and P4 torque given per step (simulate's split: a dynamic-programming optimum replayed, "
    "vehicle.optimal); regeneration first when braking, start and stop, battery limits and deratings as the Simple Hybrid.",
    use_p4=True, battery_model=True, clutch_open_braking=True, split_law=2,
))  # fmt: skip

# ---------------------------------------------------------------- braking in a turn (seed 5.4)
@dataclass(frozen=True)
class BrakingSplit:
    """How the driver's braking torque is shared between the rear machine and the friction
    brakes when braking in a turn (seed 5.4). The cornering kernel reads ``law`` (0: the
    conventional front/rear split with the rear share on the machine; 1: the machine first,
    eqs 5.41-5.46, limited by the Delta-alpha detector when one is given)."""

    name: str
    description: str
    law: int


BRAKING_SPLITS: dict[str, BrakingSplit] = {}


def register_braking_split(split: BrakingSplit) -> BrakingSplit:
    """Add a braking split to the registry (its name must be new)."""
    if split.name in BRAKING_SPLITS:
        raise ValueError(f"braking split {split.name!r} is registered already")
    BRAKING_SPLITS[split.name] = split
    return split


register_braking_split(BrakingSplit(
    "emp4_conventional_split",
    "EMP4 braking with the conventional split: the machine brakes the rear share K_sr of the request, "
    "the front friction brakes the rest (seed 5.4).",
    law=0,
))  # fmt: skip
register_braking_split(BrakingSplit(
    "limited_emp4",
    "Limited EMP4 braking: the machine brakes the whole request until the Delta-alpha detector (if any) "
    "moves part of it to the friction brakes, whose rear share the machine still takes (seed eqs 5.41-5.46).",
    law=1,
))  # fmt: skip
