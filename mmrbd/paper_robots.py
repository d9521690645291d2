"""The three papers' robots, bundled as separate base and arm URDFs in ``urdf/``.

Each robot's ``params`` uses the paper's own symbols; where a number comes from is said below and
in the URDF's header comment. See ``../shared/papers/ERRATA.md`` for the decoded equations.

``"gpi"``  Morales, Sira-Ramírez, Somolinos, Table 1. Differential drive (R = 0.1 m, b = 0.2 m),
    base m0 = 10 kg, I0 = 0.5 kg m², centre of mass a = 0.2 m ahead of O; counterbalanced planar
    2-link arm mounted at d = 0.4 m, m1 = m2 = 1 kg, I1 = I2 = 0.1 kg m², l1 = l2 = 0.3 m,
    lc1 = −m2 l1/m1 = −0.3 m, lc2 = 0; joint 2 passive, torsion spring k2 = 1 N m/rad.
    q = [x, y, θ, θ1, θ2], ν = [v, θ̇, θ̇1, θ̇2], τ = [τ_r, τ_l, τ_1].

``"rigatos"``  Rigatos et al. The paper gives no numbers; mmrbd's (ERRATA.md): base M = 40 kg,
    Iz = 2.97 kg m² (holonomic, inputs F_X, F_Y, T_Z); link 1 m1 = 4 kg, l1 = 0.5 m, lc1 = 0.25 m;
    link 2 m2 = 2.5 kg, l2 = 0.4 m, lc2 = 0.2 m; I1, I2 thin-rod values m l²/12 about the centre of
    mass; L̄ = 0.3 m (input conversion (55)). θ1 from the upward vertical, θ2 relative.
    q = [X, Y, ψ, θ1, θ2].

``"dongxu"``  Dong and Xu treat any base and arm; mmrbd's choice: differential drive
    (R = 0.1 m, b = 0.25 m, 30 kg chassis + two 1 kg wheels) and a 3-link arm (yaw, pitch, pitch;
    2, 2.5, 1.5 kg) under gravity. q = [x, y, θ, q1, q2, q3], ν = [v, ω, q̇1, q̇2, q̇3].
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import Any

from .bases import Holonomic
from .errors import UnknownNameError
from .load import load_robot
from .robot import PassiveJoint, Robot

__all__ = ["PAPER_ROBOTS", "load_paper_robot", "urdf_path"]

_GPI = {
    "m0": 10.0, "I0": 0.5, "a": 0.2, "d": 0.4, "R": 0.1, "b": 0.2,
    "m1": 1.0, "m2": 1.0, "I1": 0.1, "I2": 0.1, "l1": 0.3, "l2": 0.3,
    "lc1": -0.3, "lc2": 0.0, "k2": 1.0,
}
_RIGATOS = {
    "M": 40.0, "Iz": 2.97, "m1": 4.0, "l1": 0.5, "lc1": 0.25, "m2": 2.5, "l2": 0.4, "lc2": 0.2,
    "I1": 4.0 * 0.5**2 / 12.0, "I2": 2.5 * 0.4**2 / 12.0, "L_bar": 0.3, "h": 0.2, "g": 9.81,
}
_DONGXU = {
    "R": 0.1, "b": 0.25, "m_chassis": 30.0, "m_wheel": 1.0, "m1": 2.0, "m2": 2.5, "m3": 1.5,
    "l1": 0.2, "l2": 0.4, "l3": 0.35, "g": 9.81,
}

#: name → (base file, arm file, paper, params)
PAPER_ROBOTS: MappingProxyType[str, tuple[str, str, str, dict[str, float]]] = MappingProxyType({
    "gpi": ("gpi_base.urdf", "gpi_arm.urdf",
            "Morales, Sira-Ramírez, Somolinos: GPI observers for underactuated WMMs", _GPI),
    "rigatos": ("rigatos_base.urdf", "rigatos_arm.urdf",
                "Rigatos et al.: flatness-based control of a mobile manipulator", _RIGATOS),
    "dongxu": ("dongxu_base.urdf", "dongxu_arm.urdf",
               "Dong and Xu: robust control of mobile manipulators", _DONGXU),
})


def urdf_path(filename: str) -> Path:
    """Absolute path of a bundled URDF file (``urdf/`` in the source tree)."""
    path = Path(str(resources.files("mmrbd.urdf").joinpath(filename)))
    if not path.is_file():
        valid = [p.name for p in Path(str(resources.files("mmrbd.urdf"))).glob("*.urdf")]
        raise UnknownNameError("bundled URDF", filename, valid)
    return path


def load_paper_robot(name: str, *, geometry: bool = True) -> Robot:
    """Load one of the papers' robots: ``"gpi"``, ``"rigatos"`` or ``"dongxu"``.

    Raises:
        UnknownNameError: ``name`` is not one of them (the message lists the valid names).
    """
    if name not in PAPER_ROBOTS:
        raise UnknownNameError("paper robot", name, PAPER_ROBOTS)
    base_file, arm_file, paper, params = PAPER_ROBOTS[name]
    kwargs: dict[str, Any] = {}
    if name == "gpi":
        kwargs["passive"] = {"theta2": PassiveJoint(stiffness=params["k2"])}
    if name == "rigatos":
        kwargs["base_model"] = Holonomic()
    return load_robot(
        base=urdf_path(base_file), arm=urdf_path(arm_file), mount="arm_mount",
        geometry=geometry, name=name, params={**params, "paper": paper}, **kwargs,
    )
