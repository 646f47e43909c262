"""Generate a synthetic campus and its sessions on disk, in the NCLT layout, cached.

::

    <cache>/<preset>-<key>/
        ground_truth/groundtruth_<date>.csv        utime,x,y,z,roll,pitch,yaw at gt_hz
        images/<date>/lb3/Cam5/<utime>.tiff        JPEG TIFF, stored rotated like NCLT
        campus.png                                 map + trajectories + sample images
        world.json                                 what was generated (sizes, overlap)
        COMPLETE.json                              the manifest, written last: the folder is whole

``key`` hashes every generation parameter (:meth:`GenerationParams.key`). The folder is a
:func:`vpcframe.api.cached_folder` (the core's one cache primitive): built under a temporary name
(removed if a killed generator left it) under a file lock, so that parallel jobs generate it
once; its manifest lists every file with its size and is written last; the folder is
``fsync``-ed and renamed into place, and a world whose manifest is missing or disagrees with its
files is generated again, never reused.
"""

from __future__ import annotations

import dataclasses
import json
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from tqdm.auto import tqdm

from vpcframe.api import (
    CACHED_FOLDER_MANIFEST,
    cached_folder,
    content_key,
    is_cached_folder,
    write_nclt_groundtruth,
    write_nclt_image,
)
from vpcframe_synthetic.camera import Camera
from vpcframe_synthetic.config import SyntheticConfig
from vpcframe_synthetic.presets import TUNING_FIELDS, WorldPreset
from vpcframe_synthetic.session_spec import SessionSpec
from vpcframe_synthetic.weather import WEATHERS

if TYPE_CHECKING:  # the generator itself (scipy, matplotlib): imported by write_world
    from vpcframe_synthetic.sessions import SessionPlan
    from vpcframe_synthetic.world import World

log = logging.getLogger(__name__)

#: Bumped whenever the same parameters would generate different files (3: the sign letters
#: are drawn with Pillow's default font instead of a 5×7 bitmap font, and read left to right:
#: version 2 mirrored them).
GENERATOR_VERSION = 3
#: The camera folder written (NCLT's forward camera, the loader's default).
CAMERA = 5
COMPLETE_MARKER = CACHED_FOLDER_MANIFEST
MANIFEST_KIND = "synthetic-world"
MAP_PICTURE = "campus.png"


@dataclass(frozen=True)
class GenerationParams:
    """Everything that determines a generated world's files."""

    preset: WorldPreset
    world_seed: int
    camera: Camera
    sessions: tuple[SessionSpec, ...]
    gt_hz: float = 100.0
    jpeg_quality: int = 90

    @staticmethod
    def from_config(cfg: SyntheticConfig) -> "GenerationParams":
        """The parameters a (validated) :class:`SyntheticConfig` asks for."""
        preset = cfg.world_preset()
        return GenerationParams(
            preset=preset,
            world_seed=cfg.world_seed,
            camera=Camera(width=cfg.render_width, height=cfg.render_height,
                          hfov_deg=cfg.hfov_deg),
            sessions=(
                SessionSpec(cfg.train_date, cfg.train_weather, "train", preset.train_images),
                SessionSpec(cfg.test_date, cfg.test_weather, "test", preset.test_images),
            ),
            gt_hz=cfg.gt_hz,
            jpeg_quality=cfg.jpeg_quality,
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-able parameters, with the generator version."""
        d = dataclasses.asdict(self)
        d["generator_version"] = GENERATOR_VERSION
        return d

    def key_inputs(self) -> dict[str, Any]:
        """What changes the generated files: :meth:`to_dict` without the preset's
        ``description`` (a line for docs and logs), so rewording it does not regenerate
        cached worlds."""
        d = self.to_dict()
        d["preset"].pop("description", None)
        for name in TUNING_FIELDS:  # the key of a world made before these fields existed
            if d["preset"][name] == next(f.default for f in dataclasses.fields(WorldPreset)
                                         if f.name == name):
                d["preset"].pop(name)
        return d

    def key(self) -> str:
        """16 hex digits identifying these parameters (and the generator version): the start of
        the :func:`vpcframe.api.content_key` of :meth:`key_inputs`."""
        return content_key(self.key_inputs(), "synthetic world parameters")[:16]

    def folder_name(self) -> str:
        return f"{self.preset.name}-{self.key()}"


def _render_session(world: World, plan: SessionPlan, index: int, params: GenerationParams,
                    out_dir: Path, progress: bool) -> None:
    from vpcframe_synthetic.render import Renderer

    spec = plan.spec
    renderer = Renderer(world, WEATHERS[spec.weather], params.camera)
    write_nclt_groundtruth(out_dir, spec.date, plan.gt_rows)
    bar = tqdm(range(len(plan.image_utime)), desc=f"render {spec.date} ({spec.weather})",
               unit="img", disable=not progress, leave=False)
    for k in bar:
        x, y = plan.image_xy[k]
        img = renderer.render(float(x), float(y), float(plan.image_yaw[k]),
                              seed=[params.world_seed, index, k])
        write_nclt_image(out_dir, spec.date, CAMERA, int(plan.image_utime[k]), img,
                         quality=params.jpeg_quality)


def _summary(world: World, plans: list[SessionPlan], params: GenerationParams) -> dict:
    sessions = []
    for plan in plans:
        traj = plan.trajectory
        sessions.append({  # route length and duration: between the first and last image
            "date": plan.spec.date, "weather": plan.spec.weather, "role": plan.spec.role,
            "n_images": len(plan.image_utime), "n_gt_rows": len(plan.gt_rows),
            "route_length_m": round(float(
                np.linalg.norm(np.diff(plan.image_xy, axis=0), axis=1).sum()), 1),
            "duration_s": round(float((plan.image_utime[-1] - plan.image_utime[0]) / 1e6), 1),
            "n_stops": len(traj.stops),
            "overlap": dataclasses.asdict(plan.overlap) if plan.overlap else None,
        })
    return {
        "params": params.to_dict(), "key": params.key(),
        "n_buildings": len(world.buildings), "n_trees": len(world.trees),
        "n_poles": len(world.poles), "n_paths": len(world.network.edges),
        "path_length_m": round(float(world.network.lengths.sum()), 1),
        "sessions": sessions,
    }


def write_world(params: GenerationParams, out_dir: Path, progress: bool = True) -> dict:
    """Generate the world of ``params`` into ``out_dir`` (the NCLT layout, the campus picture
    and ``world.json``). Returns the summary written to ``world.json``. Does not write the
    completion marker (see :func:`ensure_world`).

    The only function here that imports the generator (scipy, matplotlib): finding a cached
    world from its parameters (:class:`GenerationParams`, :func:`ensure_world`) does not."""
    from vpcframe_synthetic.preview import sample_places, write_map_picture
    from vpcframe_synthetic.render import Renderer
    from vpcframe_synthetic.sessions import plan_sessions
    from vpcframe_synthetic.world import generate_world

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    world = generate_world(params.preset, params.world_seed)
    plans = plan_sessions(world, list(params.sessions), params.preset.camera_hz, params.gt_hz,
                          params.world_seed)
    for i, plan in enumerate(plans):
        _render_session(world, plan, i, params, out_dir, progress)
    places = sample_places(plans)
    renderers = [Renderer(world, WEATHERS[p.spec.weather], params.camera) for p in plans]
    images = [[renderers[k].render(*map(float, plans[k].image_xy[row[k]]),
                                   float(plans[k].image_yaw[row[k]]),
                                   seed=[params.world_seed, k, row[k]])
               for k in range(len(plans))] for row in places]
    write_map_picture(world, plans, images, places, out_dir / MAP_PICTURE)
    summary = _summary(world, plans, params)
    (out_dir / "world.json").write_text(json.dumps(summary, indent=2))
    return summary


def is_complete(folder: Path) -> bool:
    """Whether ``folder`` holds a fully generated world: its manifest (:data:`COMPLETE_MARKER`)
    is readable and of this generator version, and every file it lists is present with its
    recorded size."""
    return is_cached_folder(folder, kind=MANIFEST_KIND, version=GENERATOR_VERSION)


def ensure_world(params: GenerationParams, cache_root: Path, progress: bool = True) -> Path:
    """The folder of the world of ``params`` under ``cache_root``, generating it if needed.

    Safe against parallel callers (a file lock next to the folder: one generates, the others
    wait and reuse it) and interruptions (built under a temporary name, the manifest written
    last, then renamed into place; see :func:`vpcframe.api.cached_folder`).
    """
    folder = Path(cache_root) / params.folder_name()

    def build(tmp: Path) -> dict:
        log.info("generating synthetic world %s", folder)
        summary = write_world(params, tmp, progress=progress)
        return {"sessions": [s["date"] for s in summary["sessions"]]}

    return cached_folder(folder, build, kind=MANIFEST_KIND,
                         version=GENERATOR_VERSION, inputs=params.key_inputs(),
                         what="synthetic world")
