"""``--method sam2:CKPT``: the marked masks propagated through each episode by SAM 2's video
predictor (``transformers.Sam2VideoModel``), from a local checkpoint; nothing is downloaded.

Each object (and the robot, if marked) is one SAM 2 object, conditioned on its marked mask. An
episode with its own marked frame is followed forward and backward from it; any other episode is
followed from the dataset's marked frame, put before the episode's first frame as the frame SAM 2
remembers (its memory attends to the conditioning frame throughout, so the mark need not lie in
the episode). Frames are streamed: only the memory SAM 2 attends to is kept, so an episode of any
length fits in memory.

transformers' SAM 2 processors need torchvision, which is not installed beside this toolkit's torch;
the preprocessing is done here as theirs does it: a bilinear resize to the model's square input
size, scaling to [0, 1] and normalising by the mean and std of the checkpoint's preprocessor
config (ImageNet's if it has none). The masks come back at the images' size, each pixel going to the
object of the highest logit above ``threshold``. Settings (``--set``): ``device`` (default cpu;
e.g. cuda: episodes are then tracked one after another in the main process) and ``threshold``
(the least mask logit for a pixel to belong to an object, default 0).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from track.checkpoint import checkpoint_dir, load, quiet_transformers, track_error

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


def _preprocessor(path: Path, image_size: int) -> tuple[tuple, tuple, tuple[int, int]]:
    """(mean, std, (height, width)) from the checkpoint's video or image preprocessor config."""
    for name in ("video_preprocessor_config.json", "preprocessor_config.json"):
        f = path / name
        if f.is_file():
            try:
                p = json.loads(f.read_text())
                size = p.get("size") or {}
                hw = (int(size.get("height", image_size)), int(size.get("width", image_size)))
                return tuple(p.get("image_mean", IMAGENET_MEAN)), tuple(p.get("image_std", IMAGENET_STD)), hw
            except (ValueError, TypeError, AttributeError) as e:
                raise track_error(f"sam2 checkpoint {path}: {name} is not a preprocessor config ({e})") from None
    return IMAGENET_MEAN, IMAGENET_STD, (image_size, image_size)


class Sam2Method:
    """SAM 2 video propagation of the marked masks (see the module docstring)."""

    name = "sam2"
    needs_marks = True

    def __init__(self, arg: str | None, marks: list, marked_images: list, settings: dict | None = None, seed: int = 0):
        self.path = checkpoint_dir(arg, "sam2", "Sam2VideoModel weights")
        settings = dict(settings or {})
        self.device = str(settings.pop("device", "cpu"))
        try:
            self.threshold = float(settings.pop("threshold", 0.0))
        except ValueError:
            raise track_error("sam2 setting threshold must be a number") from None
        if settings:
            raise track_error(f"unknown sam2 setting(s) {', '.join(sorted(settings))}; sam2 takes device and threshold")
        torch, transformers = quiet_transformers("sam2")
        self._torch = torch
        self.model = load("sam2", self.path, lambda: transformers.Sam2VideoModel.from_pretrained(
            self.path, local_files_only=True).to(self.device).eval())
        size = self.model.config.image_size
        mean, std, self.size = _preprocessor(self.path, int(size[0] if isinstance(size, (list, tuple)) else size))
        self.mean = torch.tensor(mean, dtype=torch.float32).view(3, 1, 1)
        self.std = torch.tensor(std, dtype=torch.float32).view(3, 1, 1)
        # one SAM 2 object per marked object and the robot; the memory kept is what SAM 2 attends to
        cfg = self.model.config
        self.keep = max(int(cfg.num_maskmem), int(cfg.max_object_pointers_in_encoder)) + 1
        self.dataset_mark = (marks[0], marked_images[0])  # an episode's own mark is one of its frames
        self.n_objects, self.robot = len(marks[0].objects), marks[0].robot
        self.parallel = self.device == "cpu"

    def describe(self) -> dict:
        return {"checkpoint": str(self.path.resolve()), "device": self.device, "threshold": self.threshold,
                "input_size": list(self.size)}

    def _pixels(self, image: np.ndarray):
        """One RGB uint8 frame (H, W, 3) as SAM 2's normalised (3, S, S) input."""
        torch = self._torch
        x = torch.from_numpy(np.ascontiguousarray(image)).permute(2, 0, 1)[None].float()
        x = torch.nn.functional.interpolate(x, size=self.size, mode="bilinear", align_corners=False, antialias=True)
        return ((x[0] / 255.0 - self.mean) / self.std).to(self.device)

    def _stream(self, frames, labels: np.ndarray, ids: list[int]) -> list[np.ndarray]:
        """Label images of ``frames`` (an iterable of RGB frames, the first the conditioning one,
        whose label image is ``labels``), each (H, W) int8 with the object ids ``ids``."""
        torch = self._torch
        from transformers import Sam2VideoInferenceSession

        session = Sam2VideoInferenceSession(inference_device=self.device, video_storage_device=self.device,
                                            inference_state_device=self.device, dtype=torch.float32)
        out = []
        with torch.inference_mode():
            for t, image in enumerate(frames):
                H, W = image.shape[:2]
                if t == 0:
                    session.video_height, session.video_width = H, W
                    for k in ids:
                        m = torch.from_numpy((labels == k).astype(np.float32))[None, None]
                        m = torch.nn.functional.interpolate(m, size=self.size, mode="bilinear", align_corners=False,
                                                            antialias=True)
                        session.add_mask_inputs(session.obj_id_to_idx(k), 0, (m >= 0.5).float().to(self.device))
                    session.obj_with_new_inputs = list(ids)
                res = self.model(inference_session=session, frame=self._pixels(image))
                logits = torch.nn.functional.interpolate(res.pred_masks.float(), size=(H, W), mode="bilinear",
                                                         align_corners=False)[:, 0]
                best, which = logits.max(0)
                lab = torch.tensor(res.object_ids, dtype=torch.int64, device=which.device)[which]
                lab[best <= self.threshold] = 0
                out.append(lab.cpu().numpy().astype(np.int8))
                # the frame's pixels and memory older than SAM 2 looks back are not needed again
                session.processed_frames.pop(t, None)
                for d in session.output_dict_per_obj.values():
                    d["non_cond_frame_outputs"].pop(t - self.keep, None)
        return out

    def track_episode(self, images: np.ndarray, marked=None) -> np.ndarray:
        """(T, H, W) int8 labels of the episode's frames ``images`` (T, H, W, 3)."""
        mark, image = self.dataset_mark if marked is None else (marked, None)
        ids = [k for k in range(1, self.n_objects + int(self.robot) + 1) if (mark.labels == k).any()]
        if marked is None:
            return np.stack(self._stream([image, *images], mark.labels, ids)[1:])
        t0 = mark.frame
        forward = self._stream(images[t0:], mark.labels, ids)
        backward = self._stream(images[t0::-1], mark.labels, ids)[1:]
        return np.stack(backward[::-1] + forward)
