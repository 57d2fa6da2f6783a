"""riga: point cloud registration with rotation-invariant, globally-aware descriptors.

>>> import riga
>>> result = riga.register("source.ply", "target.ply", preset="indoor")
>>> result.transformation   # (4, 4), maps source into target
"""

__version__ = "0.1.0"

from riga.errors import DegenerateGeometryError, InputError, RigaError, WeightsError
from riga.geometry.cloud import PointCloud
from riga.geometry.io import load_cloud, save_cloud
from riga.model.config import RigaConfig
from riga.model.riga import RIGA
from riga.registration.pipeline import RegistrationResult, Registrator, register

__all__ = [
    "register", "Registrator", "RegistrationResult", "RIGA", "RigaConfig", "PointCloud",
    "load_cloud", "save_cloud", "RigaError", "InputError", "DegenerateGeometryError", "WeightsError",
]
