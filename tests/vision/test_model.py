"""The appendix architecture, and the fused two-model forward."""

import numpy as np
import torch
from torch import nn

from reward_vision import ArchitectureConfig, InsertionClassifier, RewardEnsemble
from reward_vision.ensemble import FusedEnsemble


def test_architecture_is_the_papers():
    m = InsertionClassifier()
    convs = [c for c in m.conv if isinstance(c, nn.Conv2d)]
    assert [c.out_channels for c in convs] == [16, 32, 16]
    assert all(c.kernel_size == (5, 5) and c.stride == (3, 3) for c in convs)
    assert ArchitectureConfig().conv_output_size() == 3
    assert (m.feature.in_features, m.feature.out_features) == (144, 8)
    assert (m.head[0].out_features, m.head[2].out_features) == (32, 1)
    f, logit = m(torch.rand(4, 3, 128, 128))
    assert f.shape == (4, 8) and logit.shape == (4,)


def test_offset_head_is_optional_and_leaves_the_papers_network_as_it_is():
    paper = InsertionClassifier()
    assert not hasattr(paper, "offset")
    assert not any(k.startswith("offset") for k in paper.state_dict())
    with_head = InsertionClassifier(ArchitectureConfig(offset_outputs=2))
    assert (with_head.offset.in_features, with_head.offset.out_features) == (8, 2)
    f, _ = with_head(torch.rand(3, 3, 128, 128))
    assert with_head.offset_from_features(f).shape == (3, 2)
    assert ArchitectureConfig.from_dict(with_head.arch.to_dict()) == with_head.arch


def test_fused_forward_equals_each_model():
    torch.manual_seed(0)
    models = [InsertionClassifier().eval() for _ in range(2)]
    x = torch.rand(3, 3, 128, 128)
    f, lg = FusedEnsemble(models)(x)
    for i, m in enumerate(models):
        fi, li = m(x)
        torch.testing.assert_close(f[:, i], fi, rtol=1e-4, atol=1e-5)
        torch.testing.assert_close(lg[:, i], li, rtol=1e-4, atol=1e-5)


def test_ensemble_uint8_path_matches_model(images):
    torch.manual_seed(1)
    models = [InsertionClassifier().eval() for _ in range(2)]
    ens = RewardEnsemble(models)
    x = torch.from_numpy(images).permute(0, 3, 1, 2).float() / 255
    with torch.no_grad():
        f0, l0 = models[0](x)
        _, l1 = models[1](x)
    p = ens.predict(images)
    np.testing.assert_allclose(p.features, f0.numpy(), rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(p.logits, torch.stack([l0, l1], 1).numpy(), rtol=1e-4, atol=1e-5)
    assert p.features.dtype == np.float32 and p.features.shape == (5, 8)
