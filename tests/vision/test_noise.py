"""The paper's three image noises: known inputs with given parameters, and their distributions."""

import math

import pytest
import torch

from reward_vision.noise import colour_gamma, image_noise, luminance_gamma, pixel_noise


def _x(b=2, value=None):
    g = torch.Generator().manual_seed(0)
    x = torch.rand(b, 3, 8, 8, generator=g)
    return torch.full_like(x, value) if value is not None else x


def test_luminance_gamma_known_gamma_same_on_all_channels():
    x = _x()
    gamma = torch.tensor([0.5, 2.0])
    y = luminance_gamma(x, gamma=gamma)
    torch.testing.assert_close(y[0], x[0] ** 0.5)
    torch.testing.assert_close(y[1], x[1] ** 2.0)
    assert luminance_gamma(torch.full((1, 3, 2, 2), 0.25), gamma=torch.tensor([0.5]))[
        0, :, 0, 0
    ].tolist() == pytest.approx([0.5, 0.5, 0.5])


def test_colour_gamma_known_gamma_per_channel():
    x = torch.full((1, 3, 2, 2), 0.25)
    y = colour_gamma(x, gamma=torch.tensor([[0.5, 1.0, 2.0]]))
    assert y[0, :, 0, 0].tolist() == pytest.approx([0.5, 0.25, 0.0625])


def test_gamma_keeps_zero_and_one():
    x = torch.tensor([0.0, 1.0]).reshape(1, 1, 1, 2).expand(1, 3, 1, 2).contiguous()
    y = luminance_gamma(x, gamma=torch.tensor([1.7]))
    assert y[0, :, 0].tolist() == [[0.0, 1.0]] * 3


def test_pixel_noise_known_noise_and_clamp():
    x = torch.full((1, 3, 1, 2), 0.5)
    noise = torch.tensor([0.1, 0.7]).reshape(1, 1, 1, 2).expand(1, 3, 1, 2)
    assert pixel_noise(x, noise=noise)[0, 0, 0].tolist() == pytest.approx([0.6, 1.0])
    assert pixel_noise(x, noise=noise, clamp=False)[0, 0, 0].tolist() == pytest.approx([0.6, 1.2])


def _log_gamma(y, x_value):
    # y = x ** gamma  =>  log gamma = log(log y / log x)
    return torch.log(torch.log(y) / math.log(x_value))


def test_luminance_gamma_distribution():
    g = torch.Generator().manual_seed(1)
    y = luminance_gamma(_x(4000, 0.5), g)
    lg = _log_gamma(y, 0.5)
    torch.testing.assert_close(lg[:, 0], lg[:, 2])  # one gamma for all channels
    assert abs(lg[:, 0, 0, 0].mean().item()) < 0.03
    assert lg[:, 0, 0, 0].std().item() == pytest.approx(0.5, abs=0.025)


def test_colour_gamma_distribution():
    g = torch.Generator().manual_seed(2)
    y = colour_gamma(_x(4000, 0.5), g)
    lg = _log_gamma(y[:, :, 0, 0], 0.5)  # (B, 3)
    assert lg.std(0).tolist() == pytest.approx([0.2, 0.2, 0.2], abs=0.012)
    assert abs(torch.corrcoef(lg.T)[0, 1].item()) < 0.06  # independent channels
    assert torch.equal(y[:, :, 0, 0], y[:, :, 3, 5])  # same gamma over the image


def test_pixel_noise_distribution():
    g = torch.Generator().manual_seed(3)
    x = _x(200, 0.5)
    d = pixel_noise(x, g) - x
    assert abs(d.mean().item()) < 0.002
    assert d.std().item() == pytest.approx(0.05, abs=0.002)


def test_image_noise_deterministic_in_range_and_equal_to_composition():
    x = _x(16)
    a = image_noise(x, torch.Generator().manual_seed(7))
    b = image_noise(x, torch.Generator().manual_seed(7))
    assert torch.equal(a, b) and a.shape == x.shape
    assert a.min() >= 0.0 and a.max() <= 1.0
    # same draws, applied one noise at a time
    g = torch.Generator().manual_seed(7)
    g_lum = torch.exp(torch.randn(16, 1, generator=g) * 0.5)
    g_col = torch.exp(torch.randn(16, 3, generator=g) * 0.2)
    noise = torch.randn(x.shape, generator=g) * 0.05
    ref = pixel_noise(colour_gamma(luminance_gamma(x, gamma=g_lum[:, 0]), gamma=g_col), noise=noise)
    torch.testing.assert_close(a, ref)


def test_noise_rejects_bad_input():
    with pytest.raises(ValueError, match="B, 3, H, W"):
        luminance_gamma(torch.rand(3, 8, 8))
    with pytest.raises(TypeError, match="float"):
        pixel_noise(torch.zeros(1, 3, 2, 2, dtype=torch.uint8))
