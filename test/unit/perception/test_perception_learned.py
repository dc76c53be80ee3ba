"""Grounded-SAM and Depth Anything through the production loading code, on tiny random checkpoints."""

from __future__ import annotations

import numpy as np
import pytest
from compass_perception.depth.depth_anything import DepthAnythingDepth, DepthAnythingSettings
from compass_perception.perception import Perceiver, PerceptionConfig
from compass_perception.segmentation.grounded_sam import (
    GroundedSamConfig,
    GroundedSamSegmenter,
    box_iou,
    nms,
    phrase_prompt,
)
from compass_perception.segmentation.weights import MissingWeightsError
from unit.perception.perception_synthetic import render_table_scene
from unit.perception.perception_tiny_models import (
    save_tiny_depth_anything,
    save_tiny_grounding_dino,
    save_tiny_sam,
)

PHRASES = ("knife", "pair of scissors", "cup")


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    root = tmp_path_factory.mktemp("tiny_models")
    return {
        "gdino": save_tiny_grounding_dino(root / "gdino"),
        "sam": save_tiny_sam(root / "sam"),
        "depth": save_tiny_depth_anything(root / "depth"),
        "relative": save_tiny_depth_anything(root / "relative", metric=False),
    }


@pytest.fixture(scope="module")
def frame():
    return render_table_scene(160, 120)


def _gsam(models, **overrides):
    return GroundedSamConfig(grounding_dino_path=str(models["gdino"]), sam_path=str(models["sam"]),
                             phrases=PHRASES, **overrides)


def test_phrase_prompt_and_token_spans(models):
    """The prompt is "a. b. c." and each phrase owns exactly its own word pieces."""
    text, spans = phrase_prompt(PHRASES)
    assert text == "knife. pair of scissors. cup."
    assert [text[a:b] for a, b in spans] == list(PHRASES)
    seg = GroundedSamSegmenter(_gsam(models))
    tokenizer = seg.detector_processor.tokenizer
    words = [tokenizer.decode([seg.input_ids[i] for i in toks]) for toks in seg.phrase_tokens]
    assert words == list(PHRASES)


def test_grounded_sam_end_to_end(models, frame):
    """Boxes pass thresholds and NMS, labels are phrases, one SAM image embedding per frame."""
    seg = GroundedSamSegmenter(_gsam(models, box_threshold=0.0, text_threshold=0.0, nms_iou=0.7,
                                     sam_box_batch=2, min_mask_pixels=1))
    calls = []
    seg.sam.vision_encoder.register_forward_hook(lambda *_: calls.append(1))
    boxes, scores, labels = seg.detect(frame.rgb)
    assert boxes.shape[1] == 4 and 1 <= boxes.shape[0] <= 12
    assert np.all(np.diff(scores) <= 0) and set(labels) <= set(PHRASES)
    assert np.all((boxes[:, :2] >= 0) & (boxes[:, 2:] <= [160, 120]) & (boxes[:, 2:] > boxes[:, :2]))
    for i in range(len(boxes)):
        assert np.all(box_iou(boxes[i], np.delete(boxes, i, axis=0)) <= 0.7 + 1e-9)
    masks = seg.segment(frame.rgb, None, frame.intrinsics)
    assert len(calls) == 1
    assert masks and all(m.mask.shape == (120, 160) and m.mask.dtype == bool for m in masks)
    assert all(m.label in PHRASES and 0.0 <= m.score <= 1.0 for m in masks)


def test_thresholds_filter_detections(models, frame):
    """A box threshold of 1 keeps nothing, and an empty detection gives no masks (no SAM call)."""
    seg = GroundedSamSegmenter(_gsam(models, box_threshold=1.0))
    calls = []
    seg.sam.vision_encoder.register_forward_hook(lambda *_: calls.append(1))
    assert seg.segment(frame.rgb, None, frame.intrinsics) == []
    assert calls == []


def test_nms_keeps_the_best_of_overlapping_boxes():
    """Greedy NMS: of two overlapping boxes the higher score survives; disjoint boxes stay."""
    boxes = np.array([[0, 0, 10, 10], [1, 1, 11, 11], [20, 20, 30, 30]], float)
    np.testing.assert_array_equal(nms(boxes, np.array([0.5, 0.9, 0.1]), 0.5), [1, 2])
    np.testing.assert_array_equal(nms(boxes, np.array([0.5, 0.9, 0.1]), 0.99), [1, 0, 2])


def test_depth_anything_metric_depth_resized_and_max_depth(models, frame):
    """Prediction is (H, W) float32 metres in (0, max_depth]; max_depth rescales the metric head exactly."""
    own = DepthAnythingDepth(DepthAnythingSettings(depth_anything_path=str(models["depth"])))
    depth = own.estimate(frame.rgb, None, frame.intrinsics)
    assert depth.shape == (120, 160) and depth.dtype == np.float32
    assert np.nanmin(depth) > 0 and np.nanmax(depth) <= 5.0 + 1e-4
    two = DepthAnythingDepth(DepthAnythingSettings(depth_anything_path=str(models["depth"]), max_depth=2.0))
    np.testing.assert_allclose(two.estimate(frame.rgb, None, frame.intrinsics), depth * 0.4, rtol=1e-4)


def test_relative_checkpoint_is_refused(models):
    """A relative-depth checkpoint cannot give metres: ValueError says so."""
    with pytest.raises(ValueError, match="relative depth"):
        DepthAnythingDepth(DepthAnythingSettings(depth_anything_path=str(models["relative"])))


def test_learned_pipeline_end_to_end(models, frame):
    """Perceiver with grounded_sam + depth_anything: objects with clouds from RGB alone."""
    config = PerceptionConfig(
        segmenter="grounded_sam", depth_source="depth_anything", points_per_object=64,
        max_object_candidates=256, min_object_points=5,
        grounded_sam=_gsam(models, box_threshold=0.0, text_threshold=0.0, min_mask_pixels=1),
        depth_anything=DepthAnythingSettings(depth_anything_path=str(models["depth"])),
    )
    result = Perceiver(config).process(frame.rgb, None, frame.intrinsics)
    assert result.objects
    for obj in result.objects:
        assert obj.label in PHRASES
        assert 5 <= obj.points.shape[0] <= 64 and np.isfinite(obj.points).all()
        assert np.all(obj.points[:, 2] > 0)
    assert result.timings["depth_ms"] > 0 and result.timings["segmentation_ms"] > 0


@pytest.mark.parametrize("field, value, parameter", [
    ("grounding_dino_path", "/nonexistent/gdino", "grounding_dino_path"),
    ("sam_path", "/nonexistent/sam", "sam_path"),
    ("sam_path", "", "sam_path"),
])
def test_missing_segmentation_weights(models, field, value, parameter):
    """Missing weights: one error naming the parameter, the path and where to get the weights."""
    kwargs = {"grounding_dino_path": str(models["gdino"]), "sam_path": str(models["sam"]), field: value}
    with pytest.raises(MissingWeightsError, match=parameter) as info:
        GroundedSamSegmenter(GroundedSamConfig(**kwargs))
    assert value in str(info.value) and "huggingface-cli download" in str(info.value)


def test_missing_depth_weights(tmp_path):
    """An existing folder without config.json is reported as such, with the parameter and the source."""
    with pytest.raises(MissingWeightsError, match="depth_anything_path.*has no config.json.*Depth-Anything"):
        Perceiver(PerceptionConfig(depth_source="depth_anything",
                                   depth_anything=DepthAnythingSettings(depth_anything_path=str(tmp_path))))


def test_too_many_phrases_for_the_detector(models):
    """A prompt longer than the detector's max_text_len is refused before any frame."""
    with pytest.raises(ValueError, match="max_text_len"):
        GroundedSamSegmenter(GroundedSamConfig(grounding_dino_path=str(models["gdino"]),
                                               sam_path=str(models["sam"]),
                                               phrases=tuple(f"thing number {i}" for i in range(20))))


def test_grounded_sam_config_validates():
    """Bad phrases and thresholds are refused with the field name."""
    with pytest.raises(ValueError, match="phrases"):
        GroundedSamConfig(phrases=("cup", " "))
    with pytest.raises(ValueError, match="box_threshold"):
        GroundedSamConfig(box_threshold=1.5)
    assert GroundedSamConfig(phrases=("Cup.",)).phrases == ("cup",)
