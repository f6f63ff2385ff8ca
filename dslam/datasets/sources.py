"""The ``dataset`` config section: which loader reads the data, and its source (simulated scans, a KITTI
download, or one of kiss-icp's loaders)."""

from __future__ import annotations

from enum import Enum
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, model_validator

from dslam.sim.params import SensorParams, TrafficParams, WorldParams
from dslam.sim.realism import Realism, sections_of
from dslam.sim.routes import RouteParams


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class DatasetKind(str, Enum):
    SIM = "sim"
    KITTI = "kitti"
    KISS_ICP = "kiss_icp"


def _as_dict(section):
    """A config section as the settings it makes: a model's explicitly set fields, None as none."""
    if section is None:
        return {}
    return section.model_dump(exclude_unset=True) if isinstance(section, BaseModel) else section


class SimSource(Strict):
    """Simulated scans along a trajectory: a KITTI poses file, or ``procedural`` for a generated route."""

    trajectory: str = "procedural"
    calib: str | None = Field(None, description="KITTI calib with Tr; poses are then camera-0 poses")
    times: str | None = Field(None, description="one timestamp a line; default: sensor rate")
    level: bool = Field(True, description="level the trajectory's heights (see dslam.sim.levelling)")
    route: RouteParams = RouteParams()
    world: WorldParams = WorldParams()
    traffic: TrafficParams = TrafficParams()
    traffic_enabled: bool = True
    realism: Realism = Field(Realism.IDEAL, description="ideal | kitti: the sensor's effects and the "
                             "world's content (dslam.sim.realism); settings under sensor and world override "
                             "the preset's")
    sensor: SensorParams = SensorParams()

    @model_validator(mode="before")
    @classmethod
    def _apply_realism(cls, v):
        if not isinstance(v, dict):
            return v
        try:
            realism = Realism(v.get("realism", Realism.IDEAL))
        except ValueError:
            return v  # the field's own validation names the key and the choices
        sections = {k: _as_dict(v.get(k)) for k in ("sensor", "world")}
        sensor = sections["sensor"]
        if isinstance(sensor, dict):
            sections["sensor"] = {**sensor, "effects": _as_dict(sensor.get("effects"))}
        if not all(isinstance(x, dict) for x in sections.values()) or not isinstance(
                sections["sensor"]["effects"], dict):
            return v  # the fields' own validation names the key
        return {**v, **sections_of(realism, sections)}


class KittiSource(Strict):
    root: str
    sequence: str | None = None


class KissIcpSource(Strict):
    loader: str = Field(description="a kiss-icp dataloader name: rosbag, mcap, ouster, generic, ...")
    path: str
    rate_hz: float = Field(10.0, gt=0)
    options: dict[str, Any] = Field(default_factory=dict, description="extra loader arguments, e.g. topic")


class DatasetConfig(Strict):
    kind: DatasetKind = DatasetKind.SIM
    sim: SimSource = SimSource()
    kitti: KittiSource | None = None
    kiss_icp: KissIcpSource | None = None
    gt: str | None = Field(None, description="ground truth of every frame: a KITTI or TUM trajectory file "
                           "of LiDAR poses (TUM associated by timestamp); replaces the loader's own")

    @model_validator(mode="after")
    def _source_present(self) -> DatasetConfig:
        if self.kind is DatasetKind.KITTI and self.kitti is None:
            raise ValueError("dataset.kind is 'kitti' but the dataset.kitti section is missing")
        if self.kind is DatasetKind.KISS_ICP and self.kiss_icp is None:
            raise ValueError("dataset.kind is 'kiss_icp' but the dataset.kiss_icp section is missing")
        if self.kind is DatasetKind.SIM and self.gt is not None:
            raise ValueError("dataset.gt: the simulator's ground truth is the trajectory it drives "
                             "(dataset.sim.trajectory)")
        return self
