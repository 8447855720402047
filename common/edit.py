"""Derived models: change one element's fields; the result is validated like a model file."""
from __future__ import annotations

import dataclasses

from .errors import ModelError
from .serialize import model_to_dict


def replace_element(model, element_id: str, validate: bool = True, **fields):
    """A copy of ``model`` with the element ``element_id`` given new field values.

    Field names are those of the element classes (``inertia``, ``stiffness``, ``ratio``,
    ``teeth``, ``lag_spring``, ``rigid_blade`` ...). For a gear, ``teeth=(N1, N2)`` also sets
    ``ratio = N1 / N2`` and ``ratio=...`` alone drops the teeth. Every check of the file
    format runs again (ModelError naming the element and field); ``validate=False`` skips
    them, for a caller that changes several elements and validates the result once
    (``validated``): an intermediate state (one rigid-blade field changed, not yet the
    others) need not be a valid model.
    """
    if "teeth" in fields and fields["teeth"] is not None and "ratio" not in fields:
        n1, n2 = fields["teeth"]
        fields["ratio"] = n1 / n2
    if "ratio" in fields and "teeth" not in fields:
        fields["teeth"] = None
    for kind in ("disks", "shafts", "gears", "rotors"):
        elements = getattr(model, kind)
        for i, el in enumerate(elements):
            if el.id == element_id:
                try:
                    new = dataclasses.replace(el, **fields)
                except TypeError as exc:
                    raise ModelError(f"cannot set {sorted(fields)}: {exc}",
                                     element=f"{kind[:-1]} '{element_id}'") from None
                items = elements[:i] + (new,) + elements[i + 1:]
                changed = dataclasses.replace(model, **{kind: items})
                return validated(changed) if validate else changed
    raise ModelError(f"no element with id '{element_id}' in model '{model.name}'")


def validated(model):
    """The model after every check of the file format (a new, validated Model)."""
    from .schema import from_dict

    return from_dict(model_to_dict(model), source=model.source)
