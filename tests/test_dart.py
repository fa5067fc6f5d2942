"""DART's demonstrations: the expert perturbed while it demonstrates, its own actions kept as the labels."""

import numpy as np
from fm2gym.baselines.dart import noisy_demonstrations


def test_noisy_demonstrations_label_with_the_experts_actions_and_repeat_by_seed():
    clean = noisy_demonstrations("fm2gym/Grasp-v2", {"features": "none"}, 1, 300000, 0.0)
    noisy = noisy_demonstrations("fm2gym/Grasp-v2", {"features": "none"}, 1, 300000, 0.3)
    again = noisy_demonstrations("fm2gym/Grasp-v2", {"features": "none"}, 1, 300000, 0.3)
    for inputs, labels, wins in (clean, noisy):
        assert inputs.dtype == labels.dtype == np.float32 and len(inputs) == len(labels) > 0
        assert np.all(np.abs(labels) <= 1.0) and wins in (0, 1)
    assert clean[2] == 1  # the expert alone grasps on this seed
    assert not np.array_equal(clean[0][: len(noisy[0])][1:], noisy[0][1 : len(clean[0])])  # the noise moved it
    assert all(np.array_equal(a, b) for a, b in zip(noisy[:2], again[:2], strict=True)) and noisy[2] == again[2]
