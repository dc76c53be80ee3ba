"""Grounded-SAM segmentation: GroundingDINO boxes from object phrases, SAM masks from those boxes.

Both models come from local directories (transformers save_pretrained layout) with
local_files_only=True. The SAM image embedding is computed once per frame; boxes are then decoded in
batches against it. torch and transformers are imported only when the segmenter is built, so the
geometric path never pays for them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from compass_common.camera import Intrinsics

from compass_perception.segmentation.base import SegmentMask
from compass_perception.segmentation.weights import require_model_dir

DETECTOR_SOURCE = "IDEA-Research/grounding-dino-tiny"
SAM_SOURCE = "facebook/sam-vit-base"


@dataclass(frozen=True)
class GroundedSamConfig:
    """Models, prompts and thresholds of the Grounded-SAM segmenter."""

    grounding_dino_path: str = ""
    sam_path: str = ""
    # Open-vocabulary object phrases to look for, e.g. ("knife", "scissors", "cup").
    phrases: tuple[str, ...] = ("object",)
    # A box is kept when its best token probability exceeds box_threshold and the probability of its
    # best-matching phrase exceeds text_threshold.
    box_threshold: float = 0.35
    text_threshold: float = 0.25
    # Class-agnostic non-maximum suppression IoU.
    nms_iou: float = 0.5
    max_detections: int = 20
    # Boxes decoded per SAM mask-decoder call.
    sam_box_batch: int = 8
    min_mask_pixels: int = 20
    device: str = "cpu"

    def __post_init__(self) -> None:
        phrases = tuple(p.strip().lower().rstrip(".").strip() for p in self.phrases)
        if not phrases or any(not p for p in phrases):
            raise ValueError(f"phrases must be non-empty strings, got {list(self.phrases)!r}")
        object.__setattr__(self, "phrases", phrases)
        for name in ("box_threshold", "text_threshold", "nms_iou"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {value}")
        for name in ("max_detections", "sam_box_batch", "min_mask_pixels"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")


def box_iou(box: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """IoU (M,) of one box (4,) [u0, v0, u1, v1] with boxes (M, 4)."""
    lo = np.maximum(box[:2], boxes[:, :2])
    hi = np.minimum(box[2:], boxes[:, 2:])
    inter = np.prod(np.clip(hi - lo, 0, None), axis=1)
    area = np.prod(box[2:] - box[:2])
    areas = np.prod(boxes[:, 2:] - boxes[:, :2], axis=1)
    return inter / np.maximum(area + areas - inter, 1e-12)


def nms(boxes: np.ndarray, scores: np.ndarray, iou_threshold: float) -> np.ndarray:
    """Indices of boxes (N, 4) kept by greedy non-maximum suppression, best score first."""
    order = np.argsort(-scores, kind="stable")
    keep = []
    while order.size:
        best = order[0]
        keep.append(best)
        order = order[1:][box_iou(boxes[best], boxes[order[1:]]) <= iou_threshold]
    return np.asarray(keep, dtype=np.int64)


def phrase_prompt(phrases: tuple[str, ...]) -> tuple[str, list[tuple[int, int]]]:
    """GroundingDINO prompt "a. b." for phrases and the character span [start, end) of each phrase."""
    text, spans = "", []
    for phrase in phrases:
        spans.append((len(text), len(text) + len(phrase)))
        text += phrase + ". "
    return text.strip(), spans


class GroundedSamSegmenter:
    """Open-vocabulary instance masks: detector boxes per phrase, SAM masks per box."""

    name = "grounded_sam"

    def __init__(self, config: GroundedSamConfig) -> None:
        import torch
        from transformers import AutoProcessor, GroundingDinoForObjectDetection, SamModel, SamProcessor

        self._torch = torch

        self.config = config
        self.device = torch.device(config.device)
        detector_dir = require_model_dir(config.grounding_dino_path, "grounding_dino_path", "GroundingDINO",
                                         DETECTOR_SOURCE)
        sam_dir = require_model_dir(config.sam_path, "sam_path", "SAM", SAM_SOURCE)
        try:
            self.detector = GroundingDinoForObjectDetection.from_pretrained(detector_dir, local_files_only=True)
            self.detector_processor = AutoProcessor.from_pretrained(detector_dir, local_files_only=True)
        except (OSError, ValueError) as exc:
            raise ValueError(f"GroundingDINO at '{detector_dir}' (parameter 'grounding_dino_path') could not "
                             f"be loaded: {exc}") from exc
        try:
            self.sam = SamModel.from_pretrained(sam_dir, local_files_only=True)
            self.sam_processor = SamProcessor.from_pretrained(sam_dir, local_files_only=True)
        except (OSError, ValueError) as exc:
            raise ValueError(f"SAM at '{sam_dir}' (parameter 'sam_path') could not be loaded: {exc}") from exc
        self.detector.to(self.device).eval()
        self.sam.to(self.device).eval()
        self.prompt, spans = phrase_prompt(config.phrases)
        encoded = self.detector_processor.tokenizer(self.prompt, return_offsets_mapping=True)
        self.input_ids = encoded["input_ids"]
        # Token positions of each phrase (special tokens and the "." separators belong to none).
        self.phrase_tokens = [
            [i for i, (a, b) in enumerate(encoded["offset_mapping"]) if b > a and start <= a and b <= end]
            for start, end in spans
        ]
        max_len = int(self.detector.config.max_text_len)
        if len(self.input_ids) > max_len:
            raise ValueError(f"the phrases make a prompt of {len(self.input_ids)} tokens; GroundingDINO reads at "
                             f"most {max_len} (max_text_len): use fewer or shorter phrases")
        if any(not tokens for tokens in self.phrase_tokens):
            raise ValueError(f"a phrase in {list(config.phrases)} produced no tokens")

    def detect(self, rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[str]]:
        """Boxes (D, 4) float [u0, v0, u1, v1] pixels, scores (D,) and labels after thresholds and NMS."""
        with self._torch.no_grad():
            return self._detect(rgb)

    def _detect(self, rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[str]]:
        height, width = rgb.shape[:2]
        cfg = self.config
        inputs = self.detector_processor(images=rgb, text=self.prompt, return_tensors="pt").to(self.device)
        if inputs["input_ids"][0].tolist() != self.input_ids:
            raise RuntimeError("GroundingDINO processor tokenised the prompt differently from its tokenizer")
        outputs = self.detector(**inputs)
        probs = outputs.logits[0].sigmoid().cpu().numpy()  # (Q, max_text_len)
        per_phrase = np.stack([probs[:, tokens].max(axis=1) for tokens in self.phrase_tokens], axis=1)
        best_phrase = per_phrase.argmax(axis=1)
        phrase_score = per_phrase.max(axis=1)
        token_score = probs[:, : len(self.input_ids)].max(axis=1)
        keep = (token_score > cfg.box_threshold) & (phrase_score > cfg.text_threshold)
        cxcywh = outputs.pred_boxes[0].cpu().numpy().astype(np.float64)
        boxes = np.concatenate([cxcywh[:, :2] - cxcywh[:, 2:] / 2, cxcywh[:, :2] + cxcywh[:, 2:] / 2], axis=1)
        boxes = np.clip(boxes * [width, height, width, height], 0, [width, height, width, height])
        valid = keep & (boxes[:, 2] > boxes[:, 0]) & (boxes[:, 3] > boxes[:, 1])
        boxes, scores, best_phrase = boxes[valid], token_score[valid], best_phrase[valid]
        order = nms(boxes, scores, cfg.nms_iou)[: cfg.max_detections]
        return boxes[order], scores[order], [cfg.phrases[i] for i in best_phrase[order]]

    def masks_from_boxes(self, rgb: np.ndarray, boxes: np.ndarray) -> np.ndarray:
        """Masks (D, H, W) bool from SAM for boxes (D, 4); one image embedding for all boxes."""
        with self._torch.no_grad():
            return self._masks_from_boxes(rgb, boxes)

    def _masks_from_boxes(self, rgb: np.ndarray, boxes: np.ndarray) -> np.ndarray:
        height, width = rgb.shape[:2]
        if boxes.shape[0] == 0:
            return np.zeros((0, height, width), dtype=bool)
        inputs = self.sam_processor(images=rgb, return_tensors="pt")
        embedding = self.sam.get_image_embeddings(inputs["pixel_values"].to(self.device))
        new_h, new_w = (int(x) for x in inputs["reshaped_input_sizes"][0])
        scale = np.array([new_w / width, new_h / height, new_w / width, new_h / height])
        out = []
        for start in range(0, boxes.shape[0], self.config.sam_box_batch):
            batch = self._torch.as_tensor(boxes[start : start + self.config.sam_box_batch] * scale,
                                    dtype=self._torch.float32, device=self.device)[None]  # (1, b, 4)
            pred = self.sam(image_embeddings=embedding, input_boxes=batch, multimask_output=False).pred_masks
            masks = self.sam_processor.image_processor.post_process_masks(
                pred.cpu(), inputs["original_sizes"], inputs["reshaped_input_sizes"]
            )[0]  # (b, 1, H, W)
            out.append(masks[:, 0].numpy().astype(bool))
        return np.concatenate(out, axis=0)

    def segment(
        self, rgb: np.ndarray, depth_m: np.ndarray | None, intrinsics: Intrinsics
    ) -> list[SegmentMask]:
        """One mask per detected box; label = best-matching phrase, score = detector confidence."""
        boxes, scores, labels = self.detect(rgb)
        masks = self.masks_from_boxes(rgb, boxes)
        return [
            SegmentMask(mask, label, float(score))
            for mask, score, label in zip(masks, scores, labels, strict=True)
            if mask.sum() >= self.config.min_mask_pixels
        ]
