"""``siglip2``: the paper's vision foundation model (SigLIP / SigLIP 2 vision tower) on object crops.

Loaded through ``transformers`` from a local checkpoint directory (``--features siglip2:PATH``);
nothing is downloaded at run time.  Each object is cropped square around its mask (with context,
as for ``embedded``) and embedded with the tower's pooled output.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from symbolize.features.base import Block, bboxes, square_crop
from symbolize.tracks import SymbolizeError


class SiglipFeatures:
    """SigLIP-family vision tower from ``path`` (a directory with ``config.json`` and weights)."""

    name = "siglip2"

    def __init__(self, path: str | Path, crop_scale: float = 1.5, batch_size: int = 64, device: str = "cpu"):
        self.path = Path(path)
        if not (self.path / "config.json").is_file():
            raise SymbolizeError(f"siglip2 checkpoint {self.path}: no config.json (expected a local "
                                 "transformers checkpoint directory; nothing is downloaded)")
        try:
            import torch
            from transformers import AutoConfig, AutoModel
        except ImportError:
            raise SymbolizeError("--features siglip2 needs the transformers package: "
                                 "pip install 'vis2plan[siglip]'") from None
        config = AutoConfig.from_pretrained(self.path, local_files_only=True)
        model = AutoModel.from_pretrained(self.path, local_files_only=True)
        # a full SigLIP model has text and vision towers; only the vision tower is used
        self.model = getattr(model, "vision_model", model).eval().to(device)
        vision_cfg = getattr(config, "vision_config", config)
        self.image_size = int(vision_cfg.image_size)
        self.dim_ = int(vision_cfg.hidden_size)
        self.crop_scale = crop_scale
        self.batch_size = batch_size
        self.device = device
        self._torch = torch
        # SigLIP's processors normalize with mean = std = 0.5 unless the checkpoint says otherwise
        pre = self.path / "preprocessor_config.json"
        mean, std = [0.5] * 3, [0.5] * 3
        if pre.is_file():
            import json

            meta = json.loads(pre.read_text())
            mean, std = meta.get("image_mean", mean), meta.get("image_std", std)
        self.mean = np.asarray(mean, np.float32).reshape(1, 3, 1, 1)
        self.std = np.asarray(std, np.float32).reshape(1, 3, 1, 1)

    def fingerprint(self) -> str:
        h = hashlib.sha1()
        for f in sorted(self.path.glob("*")):
            if f.is_file():
                h.update(f.name.encode())
                h.update(str(f.stat().st_size).encode())
        return f"siglip2-v1:{self.path.resolve()}:{h.hexdigest()[:12]}:crop={self.crop_scale}"

    def blocks(self) -> list[Block]:
        return [Block("siglip", 0, self.dim_, 1.0)]

    @property
    def dim(self) -> int:
        return self.dim_

    def extract(self, images: np.ndarray, mask: np.ndarray, robot: np.ndarray | None) -> np.ndarray:
        T = images.shape[0]
        out = np.full((T, self.dim_), np.nan, np.float32)
        box, visible = bboxes(mask)
        idx = np.nonzero(visible)[0]
        torch = self._torch
        for s in range(0, len(idx), self.batch_size):
            part = idx[s:s + self.batch_size]
            crops = np.stack([square_crop(images[t], box[t], self.crop_scale, self.image_size) for t in part])
            x = (crops.transpose(0, 3, 1, 2).astype(np.float32) / 255.0 - self.mean) / self.std
            with torch.no_grad():
                res = self.model(pixel_values=torch.from_numpy(x).to(self.device))
            pooled = getattr(res, "pooler_output", None)
            if pooled is None:
                pooled = res.last_hidden_state.mean(1)
            out[part] = pooled.float().cpu().numpy()
        return out
