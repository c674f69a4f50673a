"""The mask's blobs: the largest 8-connected group is the lead."""

import numpy as np
import torch

from fisheye_follow.model.mask_blob import keep_largest_blob, largest_blob


def test_the_largest_eight_connected_blob_is_kept_and_the_rest_dropped():
    keep = np.zeros((6, 8), bool)
    keep[0, 0] = keep[1, 1] = keep[2, 2] = True  # three cells joined only at their corners: one blob
    keep[4:6, 5:8] = True  # six cells
    keep[0, 6] = True  # one stray cell
    out = largest_blob(keep)
    assert out.sum() == 6 and out[4:6, 5:8].all()
    keep[2, 3] = keep[2, 4] = keep[1, 5] = True  # joins the diagonal to the stray cell: 7 cells
    out = largest_blob(keep)
    assert out.sum() == 7 and out[0, 0] and out[0, 6] and not out[4:6, 5:8].any()


def test_a_mask_of_one_blob_or_none_is_left_as_it_is():
    keep = np.zeros((4, 5), bool)
    assert not largest_blob(keep).any()
    keep[1:3, 1:4] = True
    np.testing.assert_array_equal(largest_blob(keep), keep)


def test_each_image_of_a_batch_keeps_its_own_largest_blob():
    keep = torch.zeros(2, 5, 6, dtype=torch.bool)
    keep[0, 0, 0] = True
    keep[0, 2:5, 2:5] = True  # image 0: the 9-cell blob
    keep[1, 0:2, 0:3] = True  # image 1: the 6-cell blob
    keep[1, 4, 5] = True
    out = keep_largest_blob(keep)
    assert out.dtype == torch.bool and out.shape == keep.shape
    assert out[0].sum() == 9 and not out[0, 0, 0]
    assert out[1].sum() == 6 and not out[1, 4, 5]
