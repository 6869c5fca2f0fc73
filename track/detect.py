"""``--method owlv2:CKPT``: the objects found by name with OWLv2, an open-vocabulary detector, then
followed by the weight-free tracker. No marks needed: each episode's first frame is laid out by
the detector (the best box per object's name, made a mask by GrabCut), the rest by
:class:`track.propagate.Propagator`.

The checkpoint is a local ``transformers`` directory (``Owlv2ForObjectDetection`` weights with its
processor: tokenizer and image processor files); nothing is downloaded. Settings (``--set``):
``robot`` (the query for the robot, default "robot gripper"; empty: no robot), ``min_score`` (the
least detection score, sigmoid of the logit, for an object to count as found; default 0: the
best box whatever its score), and every :class:`~track.propagate.PropagateConfig` field.
"""

from __future__ import annotations

import numpy as np

from track.checkpoint import checkpoint_dir, load, quiet_transformers, track_error
from track.marks import object_mask
from track.propagate import Propagator, config_from_settings


class Owlv2Method:
    """Detection by name (OWLv2) at each episode's start, propagation after it."""

    name = "owlv2"
    needs_marks = False

    def __init__(self, arg: str | None, marks: list, marked_images: list, settings: dict | None = None, seed: int = 0,
                 objects: list[str] | None = None):
        self.path = checkpoint_dir(arg, "owlv2", "Owlv2ForObjectDetection weights and its processor")
        settings = dict(settings or {})
        self.robot_query = str(settings.pop("robot", "robot gripper")).strip()
        try:
            self.min_score = float(settings.pop("min_score", 0.0))
        except ValueError:
            raise track_error("owlv2 setting min_score must be a number") from None
        self.cfg = config_from_settings(settings, "owlv2")  # the rest are propagate's
        self._torch, transformers = quiet_transformers("owlv2")
        self.model = load("owlv2", self.path, lambda: transformers.Owlv2ForObjectDetection.from_pretrained(
            self.path, local_files_only=True).eval())
        self.processor = load("owlv2", self.path, lambda: transformers.Owlv2Processor.from_pretrained(
            self.path, local_files_only=True))
        self.objects = list(objects or (marks[0].objects if marks else []))
        self.seed = seed

    def describe(self) -> dict:
        return {"checkpoint": str(self.path.resolve()), "robot": self.robot_query, "min_score": self.min_score,
                "settings": self.cfg.to_dict()}

    def boxes(self, image: np.ndarray, queries: list[str]) -> list[tuple[list[float], float]]:
        """Per query, the best box ``[x0, y0, x1, y1]`` in ``image``'s pixels and its score."""
        torch = self._torch
        H, W = image.shape[:2]
        length = int(self.model.config.text_config.max_position_embeddings)  # OWLv2's is 16 tokens
        inputs = self.processor(text=[queries], images=[image], return_tensors="pt", padding="max_length",
                                truncation=True, max_length=length)
        with torch.no_grad():
            out = self.model(**inputs)
        logits = out.logits[0]  # (patches, queries)
        boxes = out.pred_boxes[0]  # (patches, 4): cx, cy, w, h of the image padded to a square
        side = max(H, W)
        found = []
        for q in range(len(queries)):
            k = int(torch.argmax(logits[:, q]))
            cx, cy, w, h = (boxes[k] * side).tolist()
            x0, y0 = max(0.0, cx - w / 2), max(0.0, cy - h / 2)
            x1, y1 = min(float(W), cx + w / 2), min(float(H), cy + h / 2)
            if x1 - x0 < 1 or y1 - y0 < 1:  # a degenerate box: a pixel around its centre
                x0, y0 = min(max(0.0, cx - 1), W - 2.0), min(max(0.0, cy - 1), H - 2.0)
                x1, y1 = x0 + 2, y0 + 2
            found.append(([x0, y0, x1, y1], float(torch.sigmoid(logits[k, q]))))
        return found

    def layout(self, image: np.ndarray) -> tuple[np.ndarray, bool]:
        """The label image of ``image`` from the detections (objects 1..K, the robot K + 1)."""
        queries = list(self.objects) + ([self.robot_query] if self.robot_query else [])
        labels = np.zeros(image.shape[:2], np.int8)
        for k, (box, score) in enumerate(self.boxes(image, queries)):
            if score < self.min_score:
                continue
            m = object_mask(image, {"box": box}, f"owlv2 box of {queries[k]}", seed=self.seed)
            labels[m & (labels == 0)] = k + 1
        return labels, bool(self.robot_query)

    def track_episode(self, images: np.ndarray, marked=None) -> np.ndarray:
        labels0, robot = self.layout(images[0])
        return Propagator(images[0], labels0, len(self.objects), robot, self.cfg).track(images, 0, labels0)
