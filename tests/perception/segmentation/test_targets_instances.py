"""Per-pixel targets and the instances extracted from per-pixel maps."""
import numpy as np

from envs.segmenter.config import InstanceConfig
from envs.segmenter.instances import extract_instances, instance_labels
from perception.segmentation.targets import boundary_map, class_map


def two_touching_boxes() -> np.ndarray:
    mask = np.zeros((32, 48), np.uint8)
    mask[8:24, 6:20] = 1
    mask[8:24, 20:40] = 2
    return mask


def test_class_map_uses_slot_categories_and_drops_empty_slots():
    mask = two_touching_boxes()
    mask[0, 0] = 3  # a slot without a category is background
    classes = class_map(mask, np.array([2, 0, -1, -1]))
    assert classes[10, 10] == 3 and classes[10, 30] == 1 and classes[0, 0] == 0 and classes[30, 30] == 0


def test_boundary_marks_contacts_and_outlines_only_on_objects():
    mask = two_touching_boxes()
    b = boundary_map(mask, radius=1)
    assert b[15, 19] and b[15, 20]          # either side of the contact
    assert b[8, 10] and not b[7, 10]        # the outline is inside the object
    assert not b[15, 12] and not b[15, 30]  # interiors
    assert not boundary_map(mask, radius=0).any()
    assert boundary_map(mask, radius=2).sum() > b.sum()


def maps_of(mask: np.ndarray, categories: list[int], n_classes: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Confident class and boundary probabilities of a label mask."""
    classes = class_map(mask, np.array(categories))
    prob = np.full((n_classes, *mask.shape), 0.02, np.float32)
    for c in range(n_classes):
        prob[c][classes == c] = 0.94
    return prob, boundary_map(mask, 1).astype(np.float32)


def test_touching_objects_split_at_the_boundary_and_regrown():
    mask = two_touching_boxes()
    prob, bnd = maps_of(mask, [1, 2])
    view = extract_instances(prob, bnd, InstanceConfig(min_core_px=4, min_instance_px=4), out_size=(48, 32))
    assert len(view) == 2
    big, small = view.masks  # largest first
    assert (big == (mask == 2)).all() and (small == (mask == 1)).all()
    assert list(view.categories) == [2, 1]   # slots 2 and 1: mug, cup
    assert np.all((view.scores > 0.8) & (view.scores <= 1.0))
    assert np.allclose(view.category_probs.sum(1), 1.0)


def test_without_boundary_touching_objects_merge():
    mask = two_touching_boxes()
    prob, _ = maps_of(mask, [1, 1])
    labels = instance_labels(prob[0] < 0.5, np.zeros(mask.shape, bool), InstanceConfig(min_core_px=4))
    assert labels.max() == 1


def test_masks_are_upsampled_to_the_view_and_small_instances_dropped():
    mask = two_touching_boxes()
    mask[28:30, 44:46] = 3
    prob, bnd = maps_of(mask, [0, 1, 2])
    view = extract_instances(prob, bnd, InstanceConfig(min_core_px=1, min_instance_px=30), out_size=(96, 64))
    assert view.masks.shape == (2, 64, 96)
    assert abs(int(view.masks[0].sum()) - 4 * int((mask == 2).sum())) <= 4 * 16 * 2
    assert view.labels.shape == mask.shape and view.labels.max() == 2


def test_empty_view_gives_no_instances():
    prob = np.zeros((4, 16, 16), np.float32)
    prob[0] = 1.0
    view = extract_instances(prob, np.zeros((16, 16), np.float32), InstanceConfig(), out_size=(32, 32))
    assert len(view) == 0 and view.masks.shape == (0, 32, 32) and view.category_probs.shape == (0, 3)
