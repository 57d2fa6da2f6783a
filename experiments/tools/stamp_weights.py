"""Add riga_preset and riga_tensors_sha256 to a weights file's metadata (tensors unchanged)
and update the sha256 on its card: `python experiments/tools/stamp_weights.py src/riga/weights/riga-*.safetensors`."""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

from safetensors import safe_open
from safetensors.torch import save_file

from riga.atomic import atomic_path
from riga.model.weights import file_sha256, tensors_sha256

for arg in sys.argv[1:]:
    p = Path(arg)
    with safe_open(str(p), framework="pt") as f:
        meta = dict(f.metadata() or {})
        state = {k: f.get_tensor(k) for k in f.keys()}
    meta.setdefault("riga_preset", json.loads(meta["riga_config"])["name"])
    meta["riga_tensors_sha256"] = tensors_sha256(state)
    old = file_sha256(p)
    with atomic_path(p) as tmp:
        save_file(state, str(tmp), metadata=meta)
    new = file_sha256(p)
    card = p.with_suffix(".md")
    if card.is_file():
        text = card.read_text(encoding="utf-8")
        card.write_text(re.sub(r"sha256 `[0-9a-f]{64}`", f"sha256 `{new}`", text, count=1), encoding="utf-8")
    print(f"{p}: {old[:12]} -> {new[:12]}; preset {meta['riga_preset']}")
