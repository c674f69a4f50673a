"""The mask's blobs: the largest 8-connected group, or the one tracked from frame to frame, is the lead."""

import numpy as np
import pytest
import torch

from fisheye_follow.model.mask_blob import TrackedBlob, keep_largest_blob, largest_blob, make_keep_filter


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


def _frame(*blobs) -> torch.Tensor:
    """``(1, 8, 12)`` bool with the given ``(row slice, column slice)`` blocks kept."""
    keep = torch.zeros(1, 8, 12, dtype=torch.bool)
    for rows, cols in blobs:
        keep[0, rows, cols] = True
    return keep


def test_the_tracked_blob_stays_on_the_lead_when_a_larger_one_appears_beside_it():
    lead, parked = (slice(3, 5), slice(5, 7)), (slice(0, 8), slice(9, 12))  # 4 cells; a 24-cell parked car
    track = TrackedBlob(reach=1)
    assert torch.equal(track(_frame(lead)), _frame(lead))  # one blob: lifted as it is
    moved = (slice(3, 5), slice(6, 8))  # the lead one cell right: it overlaps the last lift
    assert torch.equal(track(_frame(moved, parked)), _frame(moved))  # not the larger parked car
    assert torch.equal(keep_largest_blob(_frame(moved, parked)), _frame(parked))  # which "largest" lifts
    assert not track(_frame()).any()  # an empty mask lifts nothing ...
    assert torch.equal(track(_frame(moved, parked)), _frame(moved))  # ... and the track is kept over it


def test_the_tracked_blob_starts_and_starts_again_on_the_largest():
    small, large = (slice(0, 1), slice(0, 1)), (slice(4, 7), slice(4, 7))
    track = TrackedBlob(reach=1)
    assert torch.equal(track(_frame(small, large)), _frame(large))  # no track yet: the largest
    far = (slice(0, 2), slice(9, 11))  # two blobs, neither near the last lift: the largest again
    assert torch.equal(track(_frame(small, far)), _frame(far))
    track.reset()
    assert torch.equal(track(_frame(small, (slice(5, 8), slice(0, 2)))), _frame((slice(5, 8), slice(0, 2))))
    with pytest.raises(ValueError, match="a batch of 1"):
        track(torch.zeros(2, 8, 12, dtype=torch.bool))


def test_of_two_blobs_near_the_track_the_one_overlapping_most_is_lifted():
    track = TrackedBlob(reach=1)
    track(_frame((slice(2, 6), slice(2, 6))))
    # within the track's reach (rows 1-6, columns 1-6): 6 cells of the larger left blob, 8 of the right one
    left, right = (slice(0, 8), slice(0, 2)), (slice(2, 6), slice(5, 7))
    assert torch.equal(track(_frame(left, right)), _frame(right))
    assert torch.equal(keep_largest_blob(_frame(left, right)), _frame(left))


def test_the_keep_filter_of_each_lift_mode():
    assert make_keep_filter("all") is None
    assert make_keep_filter("largest") is keep_largest_blob
    a, b = make_keep_filter("tracked"), make_keep_filter("tracked")
    assert isinstance(a, TrackedBlob) and a is not b  # a track per engine
    with pytest.raises(ValueError, match="lift_blob must be one of"):
        make_keep_filter("biggest")
