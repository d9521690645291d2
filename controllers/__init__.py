"""Control laws, observers and references built on mmrbd, installed as ``mmrbd.controllers``.

A controller is any callable ``(t, q, nu) -> tau`` and may have ``reset()`` and ``log()``.

Reusable pieces: :class:`GPIObserver` (extended-state observer of an integrator chain),
:class:`ChainTracker` (linear tracking law), :class:`Clutch`, :class:`LinearKalmanFilter`.
Paper controllers: :class:`GPIFlatController` (Morales et al.), :class:`RigatosFlatController`
(Rigatos et al.), :class:`DongXuRobust` (Dong and Xu, any arm on a differential drive or a
car-like base, :class:`CarLikeChain`), and the baseline :class:`ComputedTorque`.
Defaults for any robot: :func:`build_controller` (gains from the robot's inertia, robust bounds
in physical terms; :mod:`.gains`).
"""

from .chained import CarLikeChain, ChainedForm, ThetaChain, XChain
from .clutch import Clutch
from .computed_torque import ComputedTorque
from .dongxu import DongXuGains, DongXuRobust, RobustnessBound, chained_dynamics
from .gains import (
    ComputedTorqueGains,
    build_controller,
    computed_torque_gains,
    controller_options,
    describe_options,
    dongxu_gains,
)
from .gpi_observer import GPIObserver
from .gpi_wmm import FlatReference, GPIFlatController, circle_and_sinusoid
from .kalman import LinearKalmanFilter, discretize, discretize_noise
from .polynomials import coefficients_from_roots, repeated_root
from .references import CirclePath, RefSample, SinusoidJoints, UnicycleReference
from .rigatos import (
    FlatSample,
    RigatosFlatController,
    RigatosModel,
    extended_model,
    recover_vehicle_inputs,
)
from .tracking import ChainTracker

__all__ = [
    "CarLikeChain",
    "ChainTracker",
    "ChainedForm",
    "CirclePath",
    "Clutch",
    "ComputedTorque",
    "ComputedTorqueGains",
    "DongXuGains",
    "DongXuRobust",
    "FlatReference",
    "FlatSample",
    "GPIFlatController",
    "GPIObserver",
    "LinearKalmanFilter",
    "RefSample",
    "RigatosFlatController",
    "RigatosModel",
    "RobustnessBound",
    "SinusoidJoints",
    "ThetaChain",
    "UnicycleReference",
    "XChain",
    "build_controller",
    "chained_dynamics",
    "circle_and_sinusoid",
    "coefficients_from_roots",
    "computed_torque_gains",
    "controller_options",
    "describe_options",
    "discretize",
    "discretize_noise",
    "dongxu_gains",
    "extended_model",
    "recover_vehicle_inputs",
    "repeated_root",
]
