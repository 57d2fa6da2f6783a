"""Reading and writing point clouds.

:func:`load_cloud` turns a file, an array or an Open3D cloud into a
:class:`~riga.geometry.cloud.PointCloud`; :func:`save_cloud` writes one back.
Every problem with the input raises :class:`~riga.errors.InputError` with a
one-line message that names the file (or ``name``) and the problem. A reader
returns exactly the file's points or refuses the file: a header that does not
account for exactly its data (truncated, padded, a lying count) is refused.

Formats read (extension, case-insensitive), one module a family:

=========================  ===================================================
``.ply``                    :mod:`~riga.geometry.io.ply` (on ``plyfile``).
``.pcd``                    :mod:`~riga.geometry.io.pcd`: ascii, binary,
                            binary_compressed. Colours carried, normals read
                            when present, intensity kept in ``extra`` when the
                            file has an intensity field. A PLY mesh gives its
                            vertices.
``.xyz``, ``.xyzn``,        :mod:`~riga.geometry.io.text`: ``x y z`` (further
``.pts``                    columns ignored), ``x y z nx ny nz``; ``.pts``
                            blocks may be led by their point count, which must
                            match. Decimal commas are refused.
``.npy``, ``.pth``,         :mod:`~riga.geometry.io.arrays`: ``.npy`` (N, 3),
``.bin``                    (N, >=6) with normals in columns 3:6, or fields
                            ``x, y, z``; 3DMatch ``.pth`` (an array or tensor,
                            never arbitrary objects); KITTI ``.bin`` float32
                            ``x y z reflectance``.
``.las``, ``.laz``          :mod:`~riga.geometry.io.las` (optional ``laspy`` +
                            ``lazrs``): the header's scales and offsets applied,
                            float64, read in chunks.
``.e57``                    :mod:`~riga.geometry.io.e57` (optional ``pye57``):
                            every scan moved by its pose into the file's frame,
                            spherical scans converted, read in chunks.
``.obj``, ``.off``,         :mod:`~riga.geometry.io.meshes`: ``mesh_samples``
``.stl``                    points sampled uniformly on the surface (seeded),
                            with the face normals; a mesh without faces gives
                            its vertices.
=========================  ===================================================

Text formats accept comma or whitespace separators, ``#`` comment lines and a
UTF-8 (or UTF-16) byte-order mark. Rows with a non-finite coordinate are
dropped with a warning (an organised PCL cloud marks missing returns with NaN);
normals that are non-finite or zero are discarded (with a warning) as a whole.

``voxel_size=`` keeps the first point of each occupied voxel as the pipeline
does (:func:`~riga.geometry.sampling.voxel_downsample`); LAS/LAZ and E57 files
are voxelised while they are read, chunk by chunk.

Formats written by :func:`save_cloud`: ``.ply`` and ``.pcd`` (Open3D, binary),
``.xyz`` (text) and ``.npy``.
"""

from __future__ import annotations

from riga.geometry.io.load import SUPPORTED_EXTENSIONS, load_cloud
from riga.geometry.io.meshes import read_mesh
from riga.geometry.io.save import SAVE_EXTENSIONS, save_cloud

__all__ = ["SUPPORTED_EXTENSIONS", "SAVE_EXTENSIONS", "load_cloud", "save_cloud", "read_mesh"]
