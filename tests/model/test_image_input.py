"""Camera images into the network's input tensor."""

import numpy as np
import torch

from fisheye_follow.model.image_input import network_input


def test_one_image_or_a_batch_becomes_b_3_h_w_in_zero_one_area_resized():
    img = np.zeros((8, 12, 3), np.uint8)
    img[:, :6, 0] = 255  # the left half red
    x = network_input(img, (12, 8))
    assert x.shape == (1, 3, 8, 12) and x.dtype == torch.float32
    assert float(x[0, 0, 0, 0]) == 1.0 and float(x[0, 0, 0, -1]) == 0.0 and float(x[0, 1].max()) == 0.0
    small = network_input(np.stack([img, 255 - img]), (6, 4))  # halved: each output pixel averages 2 x 2
    assert small.shape == (2, 3, 4, 6)
    assert torch.allclose(small[0, 0, :, :3], torch.ones(4, 3)) and torch.allclose(small[0, 0, :, 3:], torch.zeros(4, 3))
    assert torch.allclose(small[1], 1.0 - small[0])
