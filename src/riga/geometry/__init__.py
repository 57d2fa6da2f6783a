"""Pure geometry on arrays and tensors: no learning, no file I/O except in :mod:`io`."""
