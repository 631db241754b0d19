"""The canonical scene model. See each module for the conventions it holds."""

from .camera import Camera, Film, Integrator, PixelFilter, RenderOptions, Sampler, convert_fov
from .lights import *  # noqa: F401,F403
from .materials import *  # noqa: F401,F403
from .media import GridMedium, HomogeneousMedium, Medium, UnknownMedium
from .scene import Scene
from .shapes import *  # noqa: F401,F403
from .spectra import RGB, Blackbody, NamedSpectrum, SampledSpectrum, Spectrum
from .textures import *  # noqa: F401,F403
