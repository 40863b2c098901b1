"""Type stubs of the ibvs package (the native module ibvs._ibvs, re-exported)."""

from os import PathLike
from typing import Any, Dict, List, Literal, Mapping, Optional, Sequence, Tuple, Union, final

import numpy as np
import numpy.typing as npt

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

__version__: str

_Frame = npt.NDArray[np.uint8]
_Joints = Union[Sequence[float], npt.NDArray[np.floating[Any]]]
_Path = Union[str, "PathLike[str]"]

class Error(Exception):
    """Every error of the ibvs library; the message is the whole cause chain."""

class VisionError(Error): ...
class BackendError(Error): ...
class FeatureError(Error): ...
class RobotError(Error): ...
class ControlError(Error): ...
class ServoError(Error): ...
class SimError(Error): ...

@final
class ThesisFeatures:
    """The thesis' six features [xg, yg, area, alpha, sx, sy] (pixels, alpha in radians)."""

    NAMES: List[str]
    @property
    def xg(self) -> float: ...
    @property
    def yg(self) -> float: ...
    @property
    def area(self) -> float: ...
    @property
    def alpha(self) -> float: ...
    @property
    def sx(self) -> float: ...
    @property
    def sy(self) -> float: ...
    def to_array(self) -> npt.NDArray[np.float64]: ...
    def to_dict(self) -> Dict[str, float]: ...

@final
class FrameResult:
    """Threshold and exact raw moments of one frame."""

    @property
    def m(self) -> List[List[int]]:
        """m[p][q] for p + q <= 6 (exact Python ints)."""
    @property
    def central(self) -> List[List[float]]:
        """mu[p][q] for p + q <= 6; VisionError without an object."""
    @property
    def centroid(self) -> Tuple[float, float]: ...
    @property
    def threshold(self) -> int: ...
    @property
    def gain(self) -> float:
        """255 / mean of the frame (eq. 2.7)."""
    @property
    def sum(self) -> int: ...
    @property
    def object_pixels(self) -> int: ...
    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...
    def features(self, principal: Optional[Tuple[float, float]] = None) -> ThesisFeatures: ...

@final
class Stages:
    """Every intermediate image of one frame (uint8, H x W)."""

    threshold: int
    gain: float
    closed: _Frame
    enhanced: _Frame
    binary: _Frame
    mask: _Frame

@final
class FrontEnd:
    """The vision front end; every backend gives bit-identical results."""

    def __new__(
        cls,
        backend: Literal["auto", "cpu", "gpu", "reference"] = "auto",
        radius: int = 10,
        speckle_radius: int = 2,
        object: Literal["dark", "light"] = "dark",
        batch: int = ...,  # 4, ibvs::gpu::DEFAULT_BATCH
    ) -> FrontEnd: ...
    @property
    def backend(self) -> Literal["cpu", "gpu", "reference"]: ...
    @property
    def notice(self) -> Optional[str]: ...
    @property
    def radius(self) -> int: ...
    @property
    def speckle_radius(self) -> int: ...
    @property
    def object(self) -> Literal["dark", "light"]: ...
    def moments(self, frame: _Frame) -> FrameResult: ...
    def moments_batch(self, frames: npt.NDArray[np.uint8]) -> List[FrameResult]: ...
    def stages(self, frame: _Frame) -> Stages: ...

@final
class IkSolution:
    @property
    def q(self) -> npt.NDArray[np.float64]: ...
    position_residual: float
    rotation_residual: float
    iterations: int

@final
class Robot:
    """A kinematic chain from root to tip of a URDF."""

    @staticmethod
    def from_urdf(path_or_builtin: _Path, root: str, tip: str) -> Robot: ...
    @staticmethod
    def from_urdf_str(xml: str, root: str, tip: str) -> Robot: ...
    @property
    def dof(self) -> int: ...
    @property
    def root(self) -> str: ...
    @property
    def tip(self) -> str: ...
    @property
    def joint_names(self) -> List[str]: ...
    @property
    def limits(self) -> List[Tuple[float, float, float]]:
        """(lower, upper, velocity) per joint."""
    def fk(self, q: _Joints) -> npt.NDArray[np.float64]: ...
    def fk_link(self, q: _Joints, link: str) -> npt.NDArray[np.float64]: ...
    def jacobian(
        self, q: _Joints, frame: Literal["root", "tip"] = "root"
    ) -> npt.NDArray[np.float64]: ...
    def ik(self, pose: npt.ArrayLike, seed: Optional[_Joints] = None) -> IkSolution: ...

@final
class Scenario:
    """A validated scenario with its robot placed."""

    @staticmethod
    def load(name_or_path: _Path) -> Scenario: ...
    @staticmethod
    def builtin() -> List[str]: ...
    @property
    def name(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def source(self) -> str: ...
    def to_dict(self) -> Dict[str, Any]: ...
    @property
    def image_size(self) -> Tuple[int, int]: ...
    @property
    def focal(self) -> float: ...
    @property
    def principal(self) -> Tuple[float, float]: ...
    @property
    def camera_model(self) -> Tuple[float, float, float]: ...
    @property
    def urdf(self) -> str: ...
    @property
    def robot(self) -> Robot: ...
    @property
    def dt(self) -> float: ...
    @property
    def max_iterations(self) -> int: ...
    @property
    def method(self) -> str: ...
    def front_end(self, backend: Literal["auto", "cpu", "gpu", "reference"] = "auto") -> FrontEnd: ...
    @property
    def taught_joints(self) -> npt.NDArray[np.float64]: ...
    @property
    def initial_joints(self) -> npt.NDArray[np.float64]: ...
    @property
    def target_pose(self) -> npt.NDArray[np.float64]: ...
    @property
    def target_outline(self) -> npt.NDArray[np.float64]: ...
    @property
    def target_symmetry(self) -> int: ...
    @property
    def target_gray(self) -> int: ...
    @property
    def background_gray(self) -> int: ...
    def project(self, q: _Joints) -> npt.NDArray[np.float64]: ...
    def render(self, q: _Joints, index: int = 0) -> _Frame: ...

@final
class Stop:
    cause: str
    detail: str

@final
class Tick:
    @property
    def qdot(self) -> Optional[npt.NDArray[np.float64]]: ...
    @property
    def stop(self) -> Optional[Stop]: ...
    @property
    def converged(self) -> bool: ...
    iteration: int
    stage: Optional[int]
    error_norm: Optional[float]
    depth: Optional[float]
    @property
    def features(self) -> Optional[npt.NDArray[np.float64]]: ...
    @property
    def twist(self) -> Optional[npt.NDArray[np.float64]]: ...
    object_pixels: Optional[int]
    @property
    def corners(self) -> Optional[npt.NDArray[np.float64]]: ...
    @property
    def mask(self) -> Optional[_Frame]: ...

@final
class Servo:
    def __new__(
        cls,
        robot: Robot,
        camera: Tuple[float, float, float],
        method: Literal["thesis", "tahri", "points"] = "thesis",
        settings: Optional[Mapping[str, Any]] = None,
        dt: float = 0.1,
        min_object_pixels: int = 50,
        min_singular_value: float = ...,  # 1e-6, ibvs::servo::DEFAULT_MIN_SINGULAR_VALUE
        depth: Literal["kinematic", "measured"] = "kinematic",
        plane_height: float = 0.0,
        front_end: Optional[FrontEnd] = None,
    ) -> Servo: ...
    @staticmethod
    def from_scenario(scenario: Scenario, front_end: Optional[FrontEnd] = None) -> Servo: ...
    @property
    def method(self) -> str: ...
    @property
    def camera(self) -> Tuple[float, float, float]: ...
    @property
    def front_end(self) -> FrontEnd: ...
    @property
    def joint_names(self) -> List[str]: ...
    @property
    def desired(self) -> Optional[npt.NDArray[np.float64]]: ...
    def teach(
        self, frame: _Frame, q: _Joints, depth: Optional[float] = None
    ) -> Tuple[npt.NDArray[np.float64], float]: ...
    def step(self, frame: _Frame, q: _Joints, depth: Optional[float] = None) -> Tick: ...

def simulate(
    scenario: Scenario,
    backend: Literal["auto", "cpu", "gpu", "reference"] = "auto",
    max_iterations: Optional[int] = None,
) -> Dict[str, Any]: ...
