"""Excitation orders of any member for Campbell diagrams: which speed the sweep's rpm is, each
member's speed relative to it from the gear ratios, and the order lines f = order x member
speed (Hz) whose crossings with the modes are critical speeds."""
from __future__ import annotations

import math
from dataclasses import dataclass

from rotortrain.common import RotortrainError
from rotortrain.common.topology import speed_ratios

MAX_ORDERS = 100           # order lines of --orders / orders= in all (each is one crossing scan)


@dataclass(frozen=True)
class OrderLine:
    """f = order x (member speed) = per_rev x rpm / 60 Hz, rpm the sweep's speed.

    member: a rotor id or a disk id; order: multiples of that member's speed (> 0);
    speed_ratio: member speed / the sweep's speed (from the gear ratios)."""

    member: str
    order: float
    speed_ratio: float

    @property
    def per_rev(self) -> float:
        """The line's multiple of the sweep's speed (the n of an n/rev line)."""
        return self.order * self.speed_ratio

    def label(self) -> str:
        return f"{self.member} {self.order:g}x (= {self.per_rev:.4g}/rev)"

    def to_dict(self):
        return {"member": self.member, "order": self.order, "speed_ratio": self.speed_ratio,
                "per_rev": self.per_rev}


def reference(model) -> str:
    """What the sweep's rpm is the speed of: every rotor (the solvers spin every rotor at
    rpm; gears are steady-state speed ratios, shafts ratio 1), or, in a model without rotors,
    the first disk of the file."""
    if model.rotors:
        return model.rotors[0].hub
    return model.disks[0].id


def reference_label(model) -> str:
    """The x-axis label of a Campbell diagram of ``model``."""
    if model.rotors:
        return "rotor speed [rpm]"
    return f"speed of disk {reference(model)} [rpm]"


def speed_ratio(model, member: str) -> float:
    """Speed of ``member`` (a rotor id or a disk id) / the sweep's speed (see ``reference``).
    A rotor: 1 (every rotor turns at rpm). A disk: its gear-ratio speed over that of the first
    rotor's hub (no rotors: the first disk). A disk order in a model whose rotor hubs turn at
    different speeds through the gears is refused (the rpm would be two speeds at once)."""
    rotors = {r.id: r for r in model.rotors}
    if member in rotors:
        return 1.0
    speeds = speed_ratios(model, model.disks[0].id)
    if member not in speeds:
        known = ", ".join([r.id for r in model.rotors] + [d.id for d in model.disks][:12])
        raise RotortrainError(f"--orders {member}: no rotor or disk {member!r} in "
                              f"{model.name} (rotors and disks: {known}...)")
    ref = reference(model)
    for r in model.rotors[1:]:
        if not math.isclose(speeds[r.hub], speeds[ref], rel_tol=1e-12):
            raise RotortrainError(
                f"--orders {member}: the rotors {model.rotors[0].id} (hub {ref}) and {r.id} "
                f"(hub {r.hub}) turn at different speeds through the gears (ratio "
                f"{speeds[r.hub] / speeds[ref]:.6g}) while the sweep spins every rotor at rpm: "
                "a disk's speed is ambiguous; give rotor orders")
    return speeds[member] / speeds[ref]


def parse_orders(specs) -> list[tuple[str, list[float]]]:
    """``["ROTOR:1,2,3", "E1:2"]`` -> [("ROTOR", [1, 2, 3]), ("E1", [2])]; every order a finite
    number > 0; MAX_ORDERS lines in all. Errors name the flag and the item."""
    out, total = [], 0
    for spec in specs or ():
        member, sep, rest = str(spec).partition(":")
        member = member.strip()
        if not sep or not member or not rest.strip():
            raise RotortrainError(f"--orders {spec!r}: expected MEMBER:ORDER[,ORDER...], e.g. "
                                  "r1:1,2,3 (a rotor id or a disk id, orders > 0)")
        values = []
        for item in rest.split(","):
            try:
                v = float(item)
            except ValueError:
                v = math.nan
            if not math.isfinite(v) or v <= 0:
                raise RotortrainError(f"--orders {spec!r}: order {item.strip()!r} is not a "
                                      "finite number > 0")
            values.append(v)
        total += len(values)
        if total > MAX_ORDERS:
            raise RotortrainError(f"--orders: at most {MAX_ORDERS} order lines in all")
        out.append((member, values))
    return out


def order_lines(model, orders) -> list[OrderLine]:
    """The OrderLines of ``orders`` ({member: [orders]}, [(member, [orders])] or CLI strings
    'MEMBER:o1,o2'), each member's speed ratio from the gear ratios (``speed_ratio``)."""
    if not orders:
        return []
    if all(isinstance(o, OrderLine) for o in orders):
        return list(orders)
    if isinstance(orders, dict):
        orders = list(orders.items())
    if all(isinstance(o, str) for o in orders):
        orders = parse_orders(orders)
    else:
        orders = parse_orders(f"{m}:{','.join(repr(float(v)) for v in vs)}"
                              for m, vs in orders)
    lines = []
    for member, values in orders:
        ratio = speed_ratio(model, member)
        lines += [OrderLine(member, v, ratio) for v in values]
    return lines
