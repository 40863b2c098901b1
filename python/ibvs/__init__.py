"""ibvs: image-based visual servoing with image moments.

numpy frames in; exact moments, the thesis' features, robot kinematics and servo steps out.
The classes are those of the Rust crate of the same name:

- ``FrontEnd``: the vision front end (CPU, GPU or the plain reference), ``moments``,
  ``moments_batch`` and ``stages``;
- ``Robot``: a kinematic chain from a URDF (``fk``, ``jacobian``, ``ik``, limits);
- ``Scenario`` and ``simulate``: the closed-loop simulator;
- ``Servo``: teach at the desired pose, then one ``step`` per frame;
- ``Error`` and one subclass per layer (``VisionError``, ``BackendError``, ``FeatureError``,
  ``RobotError``, ``ControlError``, ``ServoError``, ``SimError``). A bad argument raises
  ``TypeError`` or ``ValueError`` whose message starts with the argument's name.
"""

from ._ibvs import (
    BackendError,
    ControlError,
    Error,
    FeatureError,
    FrameResult,
    FrontEnd,
    IkSolution,
    RobotError,
    Scenario,
    Servo,
    ServoError,
    SimError,
    Stages,
    Stop,
    ThesisFeatures,
    Tick,
    VisionError,
    Robot,
    __version__,
    simulate,
)

__all__ = [
    "BackendError",
    "ControlError",
    "Error",
    "FeatureError",
    "FrameResult",
    "FrontEnd",
    "IkSolution",
    "Robot",
    "RobotError",
    "Scenario",
    "Servo",
    "ServoError",
    "SimError",
    "Stages",
    "Stop",
    "ThesisFeatures",
    "Tick",
    "VisionError",
    "__version__",
    "simulate",
]
