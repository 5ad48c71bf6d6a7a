"""The paper's three image noises (section "Visual Features and Rewards").

Each acts on a batch of RGB images scaled to [0, 1], shape (B, 3, H, W), and draws its random
numbers from the given ``torch.Generator`` (pass ``None`` for torch's global one). Each also accepts
its parameters explicitly (``gamma=...``, ``noise=...``) so it can be tested on known values.

- luminance: one gamma per image on all channels, gamma = exp(N(0, 0.5)), x -> x ** gamma
- colour:    one gamma per image and channel,      gamma = exp(N(0, 0.2)), x -> x ** gamma
- pixel:     uncorrelated noise per pixel and channel, x -> x + N(0, 0.05)

The paper writes N(0, s); we read s as the standard deviation. After the pixel noise the result is
clamped to [0, 1] (the paper does not say; an image outside [0, 1] is not an image); pass
``clamp=False`` to skip that.
"""

from __future__ import annotations

import torch

LUMINANCE_LOG_STD = 0.5
COLOUR_LOG_STD = 0.2
PIXEL_STD = 0.05


def _check(x: torch.Tensor) -> None:
    if x.ndim != 4 or x.shape[1] != 3:
        raise ValueError(f"expected images (B, 3, H, W), got shape {tuple(x.shape)}")
    if not x.is_floating_point():
        raise TypeError(f"expected float images in [0, 1], got dtype {x.dtype}")


def _gamma(x: torch.Tensor, gamma: torch.Tensor) -> torch.Tensor:
    """x ** gamma for x >= 0 and gamma > 0, as exp(gamma * log x) (several times faster than
    ``pow`` with a broadcast exponent on CPU; log 0 = -inf gives exp(-inf) = 0 = 0 ** gamma)."""
    return torch.exp(torch.log(x.clamp_min(0.0)) * gamma)


def _draw_log_normal(shape, log_std, generator, x) -> torch.Tensor:
    return torch.exp(
        torch.randn(shape, generator=generator, device=x.device, dtype=x.dtype) * log_std
    )


def luminance_gamma(
    x: torch.Tensor,
    generator: torch.Generator | None = None,
    *,
    log_std: float = LUMINANCE_LOG_STD,
    gamma: torch.Tensor | None = None,
) -> torch.Tensor:
    """x ** gamma with one gamma = exp(N(0, log_std)) per image, shared by all channels.

    ``gamma`` (shape (B,)) overrides the random draw.
    """
    _check(x)
    if gamma is None:
        gamma = _draw_log_normal((x.shape[0],), log_std, generator, x)
    return _gamma(x, gamma.reshape(-1, 1, 1, 1))


def colour_gamma(
    x: torch.Tensor,
    generator: torch.Generator | None = None,
    *,
    log_std: float = COLOUR_LOG_STD,
    gamma: torch.Tensor | None = None,
) -> torch.Tensor:
    """x ** gamma_c with gamma_c = exp(N(0, log_std)) per image and channel.

    ``gamma`` (shape (B, 3)) overrides the random draw.
    """
    _check(x)
    if gamma is None:
        gamma = _draw_log_normal((x.shape[0], 3), log_std, generator, x)
    return _gamma(x, gamma.reshape(-1, 3, 1, 1))


def pixel_noise(
    x: torch.Tensor,
    generator: torch.Generator | None = None,
    *,
    std: float = PIXEL_STD,
    noise: torch.Tensor | None = None,
    clamp: bool = True,
) -> torch.Tensor:
    """x + N(0, std) per pixel and channel, clamped to [0, 1] unless ``clamp=False``.

    ``noise`` (shape of x) overrides the random draw.
    """
    _check(x)
    if noise is None:
        noise = torch.randn(x.shape, generator=generator, device=x.device, dtype=x.dtype) * std
    y = x + noise
    return y.clamp(0.0, 1.0) if clamp else y


def image_noise(x: torch.Tensor, generator: torch.Generator | None = None) -> torch.Tensor:
    """The paper's noise operator nu: luminance gamma, then colour gamma, then pixel noise.

    The two gamma transforms are applied as one, x ** (g_lum * g_colour), which equals
    colour_gamma(luminance_gamma(x)) with the same draws (and costs one transform, not two).
    """
    _check(x)
    g_lum = _draw_log_normal((x.shape[0], 1), LUMINANCE_LOG_STD, generator, x)
    g_col = _draw_log_normal((x.shape[0], 3), COLOUR_LOG_STD, generator, x)
    return pixel_noise(_gamma(x, (g_lum * g_col).reshape(-1, 3, 1, 1)), generator)
