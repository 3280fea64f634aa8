import numpy as np

from perception.crops import CropBox, crop_image, stereo_boxes


def test_crop_pixels_sample_the_documented_full_image_positions():
    h, w = 60, 80
    v, u = np.mgrid[0:h, 0:w]
    coords = np.stack([u, v], -1).astype(np.float32)  # each pixel holds its own (u, v)
    box = CropBox(u0=10.3, v0=5.7, size=24.0)
    crop = crop_image(coords, box, 16, nearest=True)
    ij = np.stack(np.meshgrid(np.arange(16), np.arange(16), indexing="ij"), -1).reshape(-1, 2)
    expected = box.to_full(ij, 16)
    np.testing.assert_array_less(np.abs(crop.reshape(-1, 2) - expected), 0.5 + 1e-6)  # nearest pixel centre
    # Scale 1 (no blur): bilinear interpolation of a linear ramp is exact up to OpenCV's 1/32 px weights.
    bilinear = crop_image(coords, CropBox(10.3, 5.7, 16.0), 16)
    np.testing.assert_allclose(bilinear.reshape(-1, 2), CropBox(10.3, 5.7, 16.0).to_full(ij, 16), atol=1 / 32 + 1e-4)
    np.testing.assert_allclose(box.pixel_centres(16), expected)


def test_stereo_boxes_share_rows_and_size_and_follow_each_mask():
    left = np.zeros((50, 100), bool)
    left[10:30, 60:70] = True
    right = np.zeros_like(left)
    right[12:31, 40:50] = True
    a, b = stereo_boxes(left, right, margin=1.5)
    assert a.v0 == b.v0 and a.size == b.size
    assert a.size == 1.5 * 21  # joint height 9.5 .. 30.5
    assert a.u0 + a.size / 2 == 64.5 and b.u0 + b.size / 2 == 44.5
    assert stereo_boxes(left, np.zeros_like(left)) is None
