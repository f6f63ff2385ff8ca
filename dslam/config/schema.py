"""The configuration tree. Every model forbids unknown keys, so a typo is an error naming the key.

Units: metres, seconds, degrees. Paths in a YAML file are relative to that file's folder.
"""

from __future__ import annotations

from enum import Enum

from pydantic import BaseModel, ConfigDict, Field, SecretStr, model_validator

from dslam.backend import BackendKind, GlobalParams, SlidingWindowParams
from dslam.comm.inprocess import BusConfig
from dslam.comm.messages import Variant
from dslam.comm.zenoh_bus import ZenohParams
from dslam.datasets.gnss_receiver import GnssConfig
from dslam.datasets.sources import (  # noqa: F401 (DatasetKind, KissIcpSource, KittiSource, SimSource: re-exported)
    DatasetConfig,
    DatasetKind,
    KissIcpSource,
    KittiSource,
    SimSource,
)
from dslam.frontend.keyframes import KeyframeParams
from dslam.frontend.odometry import OdometryConfig
from dslam.grids.heightgrid import GridParams
from dslam.loops.detector import LoopParams
from dslam.mapping.robot_map import MapConfig


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class RobotConfig(Strict):
    name: str = Field(pattern=r"^[A-Za-z0-9_-]{1,32}$")
    start: int = Field(ge=0)
    stop: int = Field(gt=0)
    reverse: bool = False
    dataset: DatasetConfig | None = Field(None, description="this robot's own sequence (default: the "
                                          "top-level dataset); another sequence is another place")

    @model_validator(mode="after")
    def _order(self) -> RobotConfig:
        if self.stop <= self.start:
            raise ValueError(f"robot {self.name}: stop ({self.stop}) must be greater than "
                             f"start ({self.start})")
        return self


class Pace(str, Enum):
    REALTIME = "realtime"  # frames at their timestamps (divided by `speed`)
    FAST = "fast"  # as fast as the robot can


class BackHalfMode(str, Enum):
    """Where a networked robot runs what follows each scan's odometry (dslam.robot.back_half)."""

    INLINE = "inline"  # after the odometry, in the same thread
    THREAD = "thread"  # in a worker thread beside the odometry: loops and the map never hold it up


class AuthConfig(Strict):
    # a secret: written and printed as "**********", never as itself (results folders, dslam config, logs)
    key: SecretStr | None = Field(None, description="the team key (HMAC-SHA256); prefer the environment "
                                  "variable")
    key_env: str = Field("DSLAM_TEAM_KEY", description="environment variable holding the team key")


class NetConfig(Strict):
    """Robots as separate processes (``dslam robot`` / ``dslam team``)."""

    pace: Pace = Pace.REALTIME
    speed: float = Field(1.0, gt=0, description="realtime pace: data seconds per wall second")
    linger_s: float = Field(3.0, ge=0, description="after its last frame, keep exchanging for this long")
    base_port: int = Field(7447, ge=1024, le=65000,
                           description="dslam team: robot k listens on base_port + k")
    timeout_s: float = Field(3600.0, gt=0, description="dslam team: a robot still running then is killed")
    pin_cpus: bool = Field(False, description="dslam team (Linux): robot k runs on core k modulo the "
                           "cores, as if each robot had a computer of its own")
    back_half: BackHalfMode = BackHalfMode.THREAD
    back_half_queue: int = Field(50, ge=1, le=10_000, description="scans the back half may fall behind "
                                 "the odometry before the odometry waits for it")
    back_half_nice: int = Field(10, ge=0, le=19, description="the back half's thread runs this much nicer "
                                "than the odometry (Linux), so the odometry goes first on a busy core")


class PoseSource(str, Enum):
    """Which pose of its last scan a robot sends with a submap."""

    ODOMETRY = "odometry"  # KISS-ICP's pose, as the paper's messages carry
    ESTIMATE = "estimate"  # the back end's estimate of it, just after the keyframe's step (GNSS-corrected)
    # the estimate, and with every submap an earlier keyframe's estimate now and its fix (comm.settle_after):
    # the sender's later fixes and loops have settled it, and peers tie that fix to it; every pose the
    # robot hands out in the frame where GNSS first placed ENU (dslam.robot.shared_poses)
    SETTLED = "settled"


class CommConfig(Strict):
    pose: PoseSource = Field(PoseSource.ODOMETRY, description="the pose sent with a submap")
    send: list[Variant] = Field(default_factory=lambda: [Variant.D25],
                                description="submap variants sent to peers")
    measure: list[Variant] = Field(default_factory=lambda: [Variant.D2, Variant.D3],
                                   description="variants encoded for size statistics only")
    settle_after: int = Field(9, ge=1, description="with pose: settled, each submap also carries the "
                              "keyframe this many before it, as the back end now estimates it, and its fix")
    pose_sigma_m: float = Field(0.05, gt=0, description="1-sigma of a submap's pose, sent with it")
    pose_sigma_rad: float = Field(0.005, gt=0)
    # A robot makes a keyframe every 4 m or 20 degrees: 10 a second at 144 km/h. More from one peer is a
    # fault or an attack, and each one costs a place-recognition query, ICP and map work.
    max_submaps_per_s: float = Field(10.0, gt=0, description="submaps (and loops) taken from one peer per "
                                     "second of robot time (bursts of a minute's worth); the rest: "
                                     "RateLimited")
    bus: BusConfig = BusConfig()
    zenoh: ZenohParams = ZenohParams()
    auth: AuthConfig = AuthConfig()
    net: NetConfig = NetConfig()


class BackendConfig(Strict):
    """``backend: global`` (or ``sliding_window``) is short for ``backend: {kind: global}``."""

    enabled: bool = True
    kind: BackendKind = BackendKind.SLIDING_WINDOW
    reference: str | None = Field(None, description="robot whose odometry frame is the shared frame "
                                                    "(default: first)")
    sliding_window: SlidingWindowParams = SlidingWindowParams()
    global_graph: GlobalParams = GlobalParams()

    @model_validator(mode="before")
    @classmethod
    def _kind_shorthand(cls, v):
        return {"kind": v} if isinstance(v, str) else v


class EvalConfig(Strict):
    rpe_segments_m: list[float] = Field(default_factory=lambda: [100.0 * k for k in range(1, 9)],
                                        min_length=1)
    plot: bool = True
    pr_data: bool = Field(False,
                          description="store every received submap's best descriptor match (PR curves)")


class DslamConfig(Strict):
    name: str = "dslam"
    dataset: DatasetConfig = DatasetConfig()
    robots: list[RobotConfig] = Field(min_length=1)
    odometry: OdometryConfig = OdometryConfig()
    keyframes: KeyframeParams = KeyframeParams()
    grid: GridParams = GridParams()
    comm: CommConfig = CommConfig()
    loops: LoopParams = LoopParams()
    backend: BackendConfig = BackendConfig()
    mapping: MapConfig = MapConfig()
    gnss: GnssConfig = GnssConfig()
    eval: EvalConfig = EvalConfig()

    @model_validator(mode="after")
    def _unique_names(self) -> DslamConfig:
        names = [r.name for r in self.robots]
        if len(set(names)) != len(names):
            raise ValueError(f"robot names must be unique, got {names}")
        return self
