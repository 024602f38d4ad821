"""Port tables of the quadfmu FMUs: each entry is one model argument or result field and
the scalar FMI variables that carry it.

A port has the name of the model's argument (a parameter of the model's constructor, an
argument of its ``step``/``compute`` method) or of the field of what the model outputs,
so that a port table is also the mapping between the FMU and the model: the slave binds
by name, never by position. Vector signals become scalar variables ``name_x, name_y,
name_z`` (quaternions ``name_1 .. name_4``); every description carries the unit in
square brackets and the frame.
"""
from __future__ import annotations

from dataclasses import dataclass
from operator import itemgetter

from quadfmu import paper


@dataclass(frozen=True)
class Port:
    name: str                  # the model's argument or field
    type: str                  # Real | Integer | Boolean | String
    variables: tuple           # ((fmi name, start, description), ...)
    kind: str = "scalar"       # scalar | vector | inertia

    @property
    def names(self) -> tuple:
        return tuple(v[0] for v in self.variables)

    def reader(self, vrs):
        """A function of the value store that returns this port's model value."""
        if self.kind == "scalar":
            return itemgetter(vrs[0])
        get = itemgetter(*vrs)
        if self.kind == "vector":
            return get

        def inertia(values, get=get):          # J_xx, J_yy, J_zz, J_xy, J_xz, J_yz
            xx, yy, zz, xy, xz, yz = get(values)
            return ((xx, xy, xz), (xy, yy, yz), (xz, yz, zz))
        return inertia

    @property
    def size(self) -> int:
        """Number of scalar values this port's model value flattens to (0: a scalar)."""
        return 0 if self.kind == "scalar" else len(self.variables)


def scalar(name: str, type_: str, start, description: str) -> Port:
    return Port(name, type_, ((name, start, description),))


def real(name: str, start: float, description: str) -> Port:
    return scalar(name, "Real", start, description)


def vector(name: str, description: str, start=(0.0, 0.0, 0.0)) -> Port:
    """Three Real variables ``name_x``, ``name_y``, ``name_z``."""
    rows = tuple((f"{name}_{axis}", s, description.replace(" [", f" ({axis} component) [", 1))
                 for axis, s in zip("xyz", start))
    return Port(name, "Real", rows, "vector")


def quaternion(name: str, description: str, start=(0.0, 0.0, 0.0, 1.0)) -> Port:
    """Four Real variables ``name_1`` .. ``name_4``, scalar last."""
    rows = []
    for k, s in zip((1, 2, 3, 4), start):
        part = "scalar part" if k == 4 else f"vector part {k}"
        rows.append((f"{name}_{k}", s, description.replace(" [", f" ({part}) [", 1)))
    return Port(name, "Real", tuple(rows), "vector")


def inertia(name: str = "J", moments=paper.J_DIAG) -> Port:
    """The symmetric inertia tensor as its six entries J_xx ... J_yz (a 3x3 tuple for the model)."""
    rows = tuple((f"{name}_{a}{a}", m, f"inertia tensor about body {a} [kg m2], body frame")
                 for a, m in zip("xyz", moments))
    rows += tuple((f"{name}_{ab}", 0.0, f"inertia product {ab} [kg m2], body frame")
                  for ab in ("xy", "xz", "yz"))
    return Port(name, "Real", rows, "inertia")


def quad(name: str, description: str, start=(0.0, 0.0, 0.0, 0.0)) -> Port:
    """Four Real variables ``name_1`` .. ``name_4``, one per rotor."""
    rows = tuple((f"{name}_{k}", s, description.replace(" [", f" (rotor {k}) [", 1))
                 for k, s in zip((1, 2, 3, 4), start))
    return Port(name, "Real", rows, "vector")


def renamed(port: Port, prefix: str) -> Port:
    """The same port (the same model argument or field) with ``prefix`` before each FMI
    variable name: an output that carries what an input of the same FMU is called in the
    model, such as a sensor's measured ``p`` (``meas_p_x``) beside its true input ``p_x``."""
    return Port(port.name, port.type, tuple((prefix + n, s, d) for n, s, d in port.variables),
                port.kind)
