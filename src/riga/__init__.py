"""riga: point cloud registration with rotation-invariant, globally-aware descriptors.

>>> import riga
>>> result = riga.register("source.ply", "target.ply", preset="indoor")
>>> result.transformation   # (4, 4), maps source into target
"""

__version__ = "0.1.0"

from riga.errors import DegenerateGeometryError, InputError, RigaError, WeightsError
from riga.lazy import lazy_names

# The rest loads on first use (PEP 562): `riga --help` and a Ctrl-C in the first second
# then never wait on (or interrupt) the torch / Open3D imports outside the CLI's handler.

_LAZY = {
    "PointCloud": "riga.geometry.cloud",
    "load_cloud": "riga.geometry.io",
    "save_cloud": "riga.geometry.io",
    "RigaConfig": "riga.config",
    "RIGA": "riga.model.riga",
    "RegistrationResult": "riga.registration.result",
    "Registrator": "riga.pipeline",
    "register": "riga.pipeline",
}

__all__ = [
    "register", "Registrator", "RegistrationResult", "RIGA", "RigaConfig", "PointCloud",
    "load_cloud", "save_cloud", "RigaError", "InputError", "DegenerateGeometryError", "WeightsError",
]


__getattr__, __dir__ = lazy_names(__name__, _LAZY, globals())
