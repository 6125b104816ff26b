"""Type stubs of the sonomap Python module (python/sonomap_module.cpp, docs/python.md)."""

from typing import Any, Iterator, Optional, Sequence, TypedDict, Union

import numpy as np
import numpy.typing as npt

class Error(RuntimeError):
    """An error reported by the sonomap library (bad file, bad options, ...)."""

class Voxels(TypedDict):
    centers: npt.NDArray[np.float64]  # (N, 3) voxel centers, map frame, metres
    keys: npt.NDArray[np.int32]  # (N, 3)
    log_odds: npt.NDArray[np.float32]  # (N,)
    colors: npt.NDArray[np.uint8]  # (N, 3) RGB
    material: npt.NDArray[np.uint8]  # (N,) category id, 255 unknown
    confidence: npt.NDArray[np.float32]  # (N,)
    histograms: npt.NDArray[np.uint16]  # (N, 9): bins 0-7 categories, 8 unknown

class Map:
    def __init__(self, resolution_m: float = 0.05) -> None: ...
    def save(self, path: str) -> None: ...
    @property
    def resolution_m(self) -> float: ...
    def bounds(self) -> dict[str, tuple[float, float, float]]: ...
    @property
    def occupied_count(self) -> int: ...
    @property
    def free_count(self) -> int: ...
    @property
    def observed_count(self) -> int: ...
    def stats(self) -> dict[str, int]: ...
    def voxels(self) -> Voxels: ...
    def occupancy_at(self, points: npt.ArrayLike) -> npt.NDArray[np.float32]: ...
    def material_at(self, points: npt.ArrayLike) -> npt.NDArray[np.uint8]: ...
    def cast_ray(
        self, origin: npt.ArrayLike, direction: npt.ArrayLike, max_range: float
    ) -> Optional[npt.NDArray[np.float64]]: ...
    def acoustics(
        self,
        temperature_c: float = 20.0,
        humidity_percent: float = 50.0,
        pressure_kpa: float = 101.325,
        air_absorption: bool = True,
        envelope: bool = True,
        complete_objects: bool = True,
        unknown_material: str = "",
        materials: Optional[str] = None,
        assignment: Optional[str] = None,
    ) -> dict[str, Any]: ...

class Segmentation(TypedDict):
    labels: np.ndarray  # (H, W) uint8 category ids, 255 unknown
    confidence: np.ndarray  # (H, W) float32, probability of the chosen label
    probabilities: np.ndarray  # (9, H, W) float32: the 8 categories, then unknown

class Segmenter:
    """A segmentation network mapping pixels to the 8 acoustic categories (`sonomap segment`)."""
    def __init__(self, model: str = "mosaic_r3_s4_scores", threads: int = 2,
                 models_dirs: list[str] = ...) -> None: ...
    def segment(self, image: np.ndarray) -> Segmentation:
        """image: (H, W, 3) uint8 RGB. Releases the GIL; one inference at a time per Segmenter."""
        ...
    @property
    def model(self) -> str: ...

def segment(image: np.ndarray, model: str = "mosaic_r3_s4_scores") -> Segmentation:
    """One-off segmentation (loads the model each call)."""
    ...
def dense_crf(image: np.ndarray, probabilities: np.ndarray, iterations: int = 5,
              mode: str = "rgb", keep_unknown: bool = False) -> Segmentation:
    """Dense CRF on (9, H, W) float32 probabilities of an (H, W, 3) uint8 image (densecrf's
    parameters; mode 'lab': Bell et al. 2015)."""
    ...
def data_dir() -> str:
    """The data folder: $SONOMAP_DATA, else <prefix>/share/sonomap when installed, else data/."""
    ...
def load_map(path: str) -> Map: ...
def simulate(
    map: Map,
    sources: npt.ArrayLike,
    receivers: npt.ArrayLike,
    rays: int = 100000,
    order: int = 3,
    duration_s: float = 2.0,
    seed: int = 1,
    threads: int = 0,
    temperature_c: float = 20.0,
    humidity_percent: float = 50.0,
    pressure_kpa: float = 101.325,
    air_absorption: bool = True,
    envelope: bool = True,
    complete_objects: bool = True,
    scattering: float = 0.1,
    impulse_responses: bool = True,
    unknown_material: str = "",
    materials: Optional[str] = None,
    assignment: Optional[str] = None,
) -> dict[str, Any]: ...

def trace(
    map: Map,
    origin: npt.ArrayLike,
    direction: npt.ArrayLike,
    bounces: int = 3,
    max_distance_m: float = 100.0,
    air_absorption: bool = True,
    temperature_c: float = 20.0,
    humidity_percent: float = 50.0,
    pressure_kpa: float = 101.325,
    envelope: bool = True,
    complete_objects: bool = True,
    scattering: float = 0.1,
    unknown_material: str = "",
    materials: Optional[str] = None,
    assignment: Optional[str] = None,
) -> list[dict[str, Any]]:
    """The reflection path of `sonomap trace --json`: direction is a (3,) vector or
    (azimuth_deg, elevation_deg)."""
    ...

class Frame(TypedDict):
    index: int
    timestamp_s: float
    depth: npt.NDArray[np.float32]  # (H, W) metres, 0 invalid
    color: Optional[npt.NDArray[np.uint8]]  # (H, W, 3) RGB
    labels: Optional[npt.NDArray[np.uint8]]  # (H, W) category ids
    K: npt.NDArray[np.float64]  # (3, 3)
    pose: npt.NDArray[np.float64]  # (4, 4) T_world_sensor
    source: str

class Dataset(Sequence[Frame]):
    def __len__(self) -> int: ...
    def __getitem__(self, position: int) -> Frame: ...  # type: ignore[override]
    def __iter__(self) -> Iterator[Frame]: ...
    @property
    def description(self) -> str: ...

def open_dataset(path: str, *, depth_topic: str = "/camera/depth/image",
                 color_topic: str = "/camera/rgb/image_color",
                 camera_info_topic: str = "/camera/rgb/camera_info", world_frame: str = "",
                 sensor_frame: str = "") -> Dataset:
    """A dataset folder (7-Scenes, TUM RGB-D), a ROS bag (topics and TF frames as keywords) or
    'synthetic:office[:N]'."""

class Session:
    """One mapping run of `sonomap map` (config, perception chain, real-time worker, guards,
    outputs) fed with numpy frames: pipeline::MappingSession."""

    def __init__(self, config: Union[str, dict[str, Any], None] = None, **sections: dict[str, Any]) -> None:
        """config: a `sonomap map` YAML file or a dict of its sections; keyword arguments are
        sections too (map={'resolution_m': 0.05}, realtime={'enabled': True}) and win over config
        key by key."""
        ...
    def add_frame(
        self,
        depth_m: npt.NDArray[np.float32],
        color: Optional[npt.NDArray[np.uint8]],
        K: npt.NDArray[np.float64],
        T_world_sensor: npt.NDArray[np.float64],
        labels: Optional[npt.NDArray[np.uint8]] = None,
    ) -> None:
        """Offline: labelled now, integrated while the next frame is prepared. Real time: queued
        (the oldest frame is dropped when the mapper falls behind). Releases the GIL."""
        ...
    def snapshot(self) -> Map:
        """A copy of the map as it is now."""
        ...
    def finish(self) -> Map:
        """Integrates what is queued; the map (shared with the session)."""
        ...
    def write_outputs(self, dir: str) -> list[str]:
        """After finish(): map.smap, exports, mesh, acoustics.json, renders, config.yaml."""
        ...
    @property
    def stats(self) -> Optional[dict[str, Any]]: ...
    @property
    def config(self) -> str:
        """The effective config as YAML."""
        ...
    @property
    def frames(self) -> int: ...
    @property
    def labels(self) -> Optional[str]: ...

class Mapper:
    def __init__(
        self,
        resolution_m: float = 0.05,
        max_range_m: float = -1.0,
        min_depth_m: float = 0.1,
        max_depth_m: float = 4.0,
        stride_px: int = 1,
        exact_rays: bool = False,
        threads: int = 2,
        model: Optional[str] = None,
        config: Optional[str] = None,
        cnn_threads: int = 0,
    ) -> None:
        """model (a name, or 'default') or config (a `sonomap map` YAML file): label every frame
        with the network chain of `sonomap map` (then add_frame takes no labels)."""
        ...
    def add_frame(
        self,
        depth_m: npt.NDArray[np.float32],
        color: Optional[npt.NDArray[np.uint8]],
        K: npt.NDArray[np.float64],
        T_world_sensor: npt.NDArray[np.float64],
        labels: Optional[npt.NDArray[np.uint8]] = None,
    ) -> dict[str, int]: ...
    def finish(self) -> Map: ...
    @property
    def map(self) -> Map: ...
    @property
    def frames(self) -> int: ...
    @property
    def labels(self) -> Optional[str]:
        """What labels the frames (as `sonomap map` prints it), or None."""
        ...
