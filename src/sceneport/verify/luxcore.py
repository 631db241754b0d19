"""Render a LuxCore `.cfg` (or a LuxRender v1 `.lxs` through ParseLXS) with
pyluxcore, for comparisons of brightness.

The render is made comparable: CPU path tracing (PATHCPU), a box pixel filter
of width 0.5 (FORMAT-FACTS: LuxCore's default filter blurs by about a pixel),
one image pipeline that is only ``TONEMAP_LINEAR`` (LuxCore's default
pipeline is an automatic tone map plus gamma 2.2) with the scale of the
.cfg's own first linear step (the scene's exposure) or 1, the given size and
samples per pixel (or halt time) and seed. Whatever the .cfg says about these
is overridden; the scene itself is untouched.

LuxCore resolves the file names of a scene against the current folder (the
folder it was started in); `render` runs with the .cfg's folder as the
current folder, or `root` when given.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import re
import threading
import time
from dataclasses import dataclass, field

import numpy as np

_LOCK = threading.Lock()
# Lines about this machine's devices, not about the scene.
_MACHINE = re.compile(r"No CUDA API available|No OpenCL platform|OpenCL|CUDA support")
_LOG: list[str] = []


class LuxCoreUnavailable(RuntimeError):
    pass


def _pyluxcore():
    # Once pyluxcore is loaded, reading an EXR with the OpenEXR module
    # (sceneport.assets.images) aborts the process ("free(): invalid
    # pointer", measured with pyluxcore 2.11.2); loading OpenEXR first lets
    # both work. Mitsuba still cannot render in the same process: use
    # luxcore_process.render there (the cause is pyluxcore's tbbmalloc proxy).
    try:
        import OpenEXR  # noqa: F401
    except ImportError:
        pass
    try:
        with open(os.devnull, "w") as null, contextlib.redirect_stdout(null):
            import pyluxcore  # prints which libraries it loaded
    except ImportError as e:
        raise LuxCoreUnavailable("pyluxcore is not installed: pip install pyluxcore") from e
    return pyluxcore


_initialised = False


def _init(lux) -> None:
    global _initialised
    if not _initialised:
        lux.Init(_LOG.append)
        # A Python log handler called while the interpreter shuts down crashes it.
        atexit.register(lux.SetLogHandler, None)
        _initialised = True


@dataclass
class LuxRender:
    image: np.ndarray  # float32 (h, w, 3), linear RGB, first row = top of the image
    seconds: float  # wall time of the render itself (not of the scene loading)
    log: list[str] = field(default_factory=list)  # everything LuxCore logged

    def warnings(self) -> list[str]:
        """Log lines where LuxCore complains (WARNING, error, unknown, ...)."""
        bad = re.compile(r"warning|error|unknown|not supported|deprecated|ignor", re.I)
        return [ln.strip() for ln in self.log if bad.search(ln) and not _MACHINE.search(ln)]


def _parse_lxs(lux, lxs_path: str, v1_window: bool):
    """ParseLXS `lxs_path` (relative to the current folder): the render
    configuration and the scene. Fix-ups of ParseLXS's own faults (pyluxcore
    2.11.2; the same ones tests/luxrender_parselxs.py applies), so that a
    render shows the scene and not the importer:
    - the camera comes out as ``scene.GetCamera().*``: renamed to
      ``scene.camera.*`` (LuxCore otherwise finds no camera and uses its default);
    - the Preetham ``sky`` light it makes no longer exists in LuxCore: ``sky2``;
    - `v1_window`: without a ``screenwindow`` LuxCore puts the field of view on
      the longer image axis (FORMAT-FACTS), LuxRender v1 on the shorter one
      (luxrender cameras/perspective.cpp): LuxRender's default window is added."""
    cfg, scn = lux.Properties(), lux.Properties()
    lux.ParseLXS(lxs_path, cfg, scn)
    text = scn.ToString().replace("scene.GetCamera().", "scene.camera.")
    text = re.sub(r'^(scene\.lights\.[^.]+\.type) = "sky"$', r'\1 = "sky2"', text, flags=re.M)
    if v1_window and "scene.camera.screenwindow" not in text:
        ratio = cfg.Get("film.width", [640]).GetInt() / cfg.Get("film.height", [480]).GetInt()
        window = (-ratio, ratio, -1, 1) if ratio > 1 else (-1, 1, -1 / ratio, 1 / ratio)
        text += "scene.camera.screenwindow = %s\n" % " ".join(repr(float(x)) for x in window)
    scene_props = lux.Properties()
    scene_props.SetFromString(text)
    return cfg, scene_props


def render(cfg_path: str, width: int | None = None, height: int | None = None, spp: int = 16,
           halt_time: float | None = None, seed: int = 1, root: str | None = None,
           max_depth: int | None = None, lxs: bool = False, lxs_v1_window: bool = True) -> LuxRender:
    """Render `cfg_path`. `width`/`height` default to the .cfg's film size
    (one of them given: the other keeps the aspect ratio). `halt_time`
    (seconds) replaces `spp` when given. With `lxs`, `cfg_path` is a
    LuxRender v1 `.lxs` read by pyluxcore's ParseLXS (see `_parse_lxs`),
    rendered with the same fixed pipeline.

    This loads pyluxcore into the calling process, which then can no longer
    use numpy memory from before, OpenEXR, Mitsuba or FLIP safely: call it
    through `luxcore_process.render` unless the process is a throwaway."""
    lux = _pyluxcore()
    cfg_path = os.path.abspath(cfg_path)
    workdir = os.path.abspath(root) if root else os.path.dirname(cfg_path)
    with _LOCK:
        _init(lux)
        del _LOG[:]
        cwd = os.getcwd()
        os.chdir(workdir)
        try:
            scene_props = None
            if lxs:
                props, scene_props = _parse_lxs(lux, cfg_path, lxs_v1_window)
            else:
                props = lux.Properties(cfg_path)
            w0 = props.Get("film.width", [640]).GetInt()
            h0 = props.Get("film.height", [480]).GetInt()
            if width and not height:
                height = max(1, round(width * h0 / w0))
            elif height and not width:
                width = max(1, round(height * w0 / h0))
            width, height = width or w0, height or h0
            # the scene's exposure: the scale of a first TONEMAP_LINEAR step (what
            # sceneport writes), kept; any other pipeline step is replaced
            exposure = 1.0
            for first in ("film.imagepipelines.0.0.", "film.imagepipeline.0."):
                if props.Get(first + "type", ["NONE"]).GetString().upper() == "TONEMAP_LINEAR":
                    exposure = props.Get(first + "scale", [1.0]).GetFloat()
                    break
            # GetAllNamesRE matches whole names (boost::regex_match)
            for name in list(props.GetAllNamesRE(r"(film\.(imagepipelines?|outputs|filter)\.|batch\.).*|"
                                                 r"film\.(width|height)")):
                props.Delete(name)
            settings = {
                "renderengine.type": "PATHCPU", "sampler.type": "SOBOL",
                "renderengine.seed": seed, "film.width": width, "film.height": height,
                "film.filter.type": "BOX", "film.filter.width": 0.5,
                "film.imagepipelines.0.0.type": "TONEMAP_LINEAR",
                "film.imagepipelines.0.0.scale": exposure,
                "film.outputs.0.type": "RGB_IMAGEPIPELINE", "film.outputs.0.index": 0,
                "film.outputs.0.filename": "verify.exr",
                "native.threads.count": 2,
            }
            if halt_time is not None:
                settings["batch.halttime"] = float(halt_time)
            else:
                settings["batch.haltspp"] = int(spp)
            if max_depth is not None:
                settings["path.pathdepth.total"] = int(max_depth)
            for k, v in settings.items():
                props.Set(lux.Property(k, v))
            if scene_props is None:
                config = lux.RenderConfig(props)
            else:
                scene = lux.Scene()
                scene.Parse(scene_props)
                config = lux.RenderConfig(props, scene)
            session = lux.RenderSession(config)
            t0 = time.perf_counter()
            session.Start()
            # Halt conditions are checked only by UpdateStats (WaitForDone alone never returns).
            while True:
                session.UpdateStats()
                if session.HasDone():
                    break
                time.sleep(0.02)
            seconds = time.perf_counter() - t0
            session.Stop()
            film = session.GetFilm()
            buf = np.zeros(width * height * 3, dtype=np.float32)
            film.GetOutputFloat(lux.FilmOutputType.RGB_IMAGEPIPELINE, buf, 0)
        finally:
            os.chdir(cwd)
        log = list(_LOG)
    # GetOutputFloat returns rows bottom-up (FORMAT-FACTS): flip to top-down.
    image = buf.reshape(height, width, 3)[::-1].copy()
    return LuxRender(image, seconds, log)
