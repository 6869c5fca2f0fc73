"""``siglip2``: the paper's vision foundation model (SigLIP / SigLIP 2) on object crops.

Loaded through ``transformers`` from a local checkpoint directory (``--features siglip2:PATH``);
nothing is downloaded at run time.  Each object is cropped square around its mask (with context,
as for ``embedded``) and embedded with the model's pooled image features.  A checkpoint with a
``preprocessor_config.json`` is preprocessed by its own image processor (SigLIP 2's NaFlex
patching included); one without is resized and normalized with SigLIP's mean = std = 0.5.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from symbolize.features.base import Block, bboxes, square_crop
from symbolize.tracks import SymbolizeError


class SiglipFeatures:
    """A SigLIP-family model from ``path`` (a directory with ``config.json`` and weights)."""

    name = "siglip2"

    def __init__(self, path: str | Path, crop_scale: float = 1.5, batch_size: int = 64, device: str = "cpu"):
        self.path = Path(path)
        if not (self.path / "config.json").is_file():
            raise SymbolizeError(f"siglip2 checkpoint {self.path}: no config.json (expected a local "
                                 "transformers checkpoint directory; nothing is downloaded)")
        try:
            import torch
            import transformers
        except ImportError:
            raise SymbolizeError("--features siglip2 needs the transformers package: "
                                 "pip install 'vis2plan[siglip]'") from None
        transformers.logging.set_verbosity_error()
        self._torch = torch
        try:
            self.model = transformers.AutoModel.from_pretrained(self.path, local_files_only=True).eval().to(device)
        except (OSError, ValueError) as e:
            raise SymbolizeError(f"siglip2 checkpoint {self.path}: cannot load ({str(e).splitlines()[0]})") from None
        self.processor = None
        if (self.path / "preprocessor_config.json").is_file():
            self.processor = transformers.AutoImageProcessor.from_pretrained(self.path, local_files_only=True)
        cfg = self.model.config
        vision_cfg = getattr(cfg, "vision_config", cfg)
        self.image_size = int(getattr(vision_cfg, "image_size", 224) or 224)
        self.crop_scale = crop_scale
        self.batch_size = batch_size
        self.device = device
        self.dim_ = int(self._embed(np.zeros((1, self.image_size, self.image_size, 3), np.uint8)).shape[1])

    def _embed(self, crops: np.ndarray) -> np.ndarray:
        torch = self._torch
        if self.processor is not None:
            inputs = dict(self.processor(images=list(crops), return_tensors="pt"))
        else:
            x = crops.transpose(0, 3, 1, 2).astype(np.float32) / 255.0
            inputs = {"pixel_values": torch.from_numpy((x - 0.5) / 0.5)}
        inputs = {k: v.to(self.device) for k, v in inputs.items()}
        with torch.no_grad():
            if hasattr(self.model, "get_image_features"):  # a full image-text model
                out = self.model.get_image_features(**inputs)
            else:  # a vision tower alone
                out = self.model(**inputs)
        if not torch.is_tensor(out):
            out = out.pooler_output if getattr(out, "pooler_output", None) is not None else out.last_hidden_state.mean(1)
        return out.float().cpu().numpy()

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
        out = np.full((images.shape[0], self.dim_), np.nan, np.float32)
        box, visible = bboxes(mask)
        idx = np.nonzero(visible)[0]
        for s in range(0, len(idx), self.batch_size):
            part = idx[s:s + self.batch_size]
            crops = np.stack([square_crop(images[t], box[t], self.crop_scale, self.image_size) for t in part])
            out[part] = self._embed(crops)
        return out
