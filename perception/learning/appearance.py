"""Randomised looks for synthetic training images: how a cable, its table, the light and the sensor look.

Geometry and visibility come from the sim's renderer (`hardware.sim.rendering`): its z-buffer says
which cable, at which arc length, each pixel shows, so the over/under labels read back from it stay
exact whatever this module paints. Here each visible cable pixel gets its cross-section position
u in [-1, 1] (signed distance from the centreline over the radius), and from it:
  - cylinder shading from a light in any direction and a specular line along the cable (Blinn-Phong);
  - a texture on the surface: matte, braided (two crossed helices), twisted (one helix), striped
    (lengthwise), printed marks (dark bands along the cable);
  - soft shadows an over strand casts on what lies beneath it (the height map shifted away from the light);
  - uneven light and vignetting over the image, a textured table with specks;
  - exposure (a gain that saturates the cable's top), gamma, blur and Poisson-Gaussian sensor noise.
`AppearanceSpec` holds every range (one place; the data set's manifest records it); `draw_look`
draws one image's `Look` from it, and `paint` applies a look to a rendered view.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from hardware.sim.rendering import CableDrawing, RenderedView, densify_centreline

TEXTURES = ("matte", "braided", "twisted", "striped", "printed")
_STRIPES = 3  # lengthwise stripes round a striped cable
_MARK_LENGTH_SHARE = 0.25  # share of a printed-mark period that is dark


@dataclass(frozen=True)
class AppearanceSpec:
    """Ranges of the randomised look (each sampled uniformly per image)."""

    plain_share: float = 0.2  # images left in the sim camera's own look, so the simulated scenes stay covered
    background_level: tuple[float, float] = (0.0, 70.0)  # table grey level before light and exposure
    cable_contrast: tuple[float, float] = (45.0, 230.0)  # cable albedo above the table (faint to bright)
    cable_spread: tuple[float, float] = (0.75, 1.0)  # each cable's albedo share (cables of different colours)
    ambient: tuple[float, float] = (0.15, 0.55)  # share of the albedo lit from everywhere
    light_elevation_deg: tuple[float, float] = (35.0, 90.0)  # 90: straight overhead
    specular_strength: tuple[float, float] = (0.0, 0.6)  # highlight peak, as a share of full scale
    specular_exponent: tuple[float, float] = (6.0, 40.0)  # low: a broad sheen, high: a thin line
    texture_weights: tuple[float, ...] = (0.2, 0.3, 0.2, 0.15, 0.15)  # TEXTURES
    texture_contrast: tuple[float, float] = (0.1, 0.45)  # darkest share of the texture pattern
    texture_period_px: tuple[float, float] = (3.0, 12.0)  # braid / twist pitch along the cable
    mark_period_px: tuple[float, float] = (15.0, 60.0)  # printed marks' spacing
    shadow_probability: float = 0.7
    shadow_offset_px: tuple[float, float] = (1.0, 6.0)  # how far a strand's shadow falls from it
    shadow_softness_px: tuple[float, float] = (0.8, 3.5)  # Gaussian sd of the shadow's edge
    shadow_strength: tuple[float, float] = (0.2, 0.65)  # light lost in full shadow
    uneven_light: tuple[float, float] = (0.0, 0.45)  # light lost at the image's darkest place
    vignetting: tuple[float, float] = (0.0, 0.45)  # light lost at the corners
    background_texture_levels: tuple[float, float] = (0.0, 18.0)  # grain amplitude on the table
    specks: tuple[int, int] = (0, 80)  # dust and crumbs on the table
    exposure_gain: tuple[float, float] = (0.8, 1.7)  # above ~1.1 a bright cable's top saturates
    gamma: tuple[float, float] = (0.6, 1.5)
    blur_sigma_px: tuple[float, float] = (0.0, 1.5)
    read_noise_sd: tuple[float, float] = (0.0, 8.0)  # grey levels
    shot_noise_gain: tuple[float, float] = (0.0, 0.3)  # variance per grey level of signal


@dataclass(frozen=True)
class Look:
    """One image's drawn appearance (angles in radians, levels in 0-255 grey)."""

    background_level: float
    cable_levels: tuple[float, ...]  # per cable
    ambient: float
    light_azimuth_rad: float
    light_elevation_rad: float
    specular_strength: float
    specular_exponent: float
    texture: str
    texture_contrast: float
    texture_period_px: float
    mark_period_px: float
    shadow_strength: float  # 0: no shadows
    shadow_offset_px: float
    shadow_softness_px: float
    uneven_light: float
    vignetting: float
    background_texture_levels: float
    specks: int
    exposure_gain: float
    gamma: float
    blur_sigma_px: float
    read_noise_sd: float
    shot_noise_gain: float
    seed: int  # the look's own random fields (table grain, specks, light field, noise)


def draw_look(rng: np.random.Generator, spec: AppearanceSpec, cable_count: int) -> Look:
    """One image's look from the spec's ranges."""
    background = float(rng.uniform(*spec.background_level))
    contrast = float(rng.uniform(*spec.cable_contrast))
    levels = tuple(float(min(background + contrast, 255.0) * rng.uniform(*spec.cable_spread)) for _ in range(cable_count))
    weights = np.asarray(spec.texture_weights, np.float64)
    if weights.shape != (len(TEXTURES),):
        raise ValueError(f"AppearanceSpec.texture_weights needs one weight per texture {TEXTURES}, got {spec.texture_weights}")
    shadowed = spec.shadow_probability > 0 and rng.random() < spec.shadow_probability
    return Look(
        background_level=background,
        cable_levels=tuple(max(level, background + spec.cable_contrast[0]) for level in levels),
        ambient=float(rng.uniform(*spec.ambient)),
        light_azimuth_rad=float(rng.uniform(0, 2 * np.pi)),
        light_elevation_rad=float(np.radians(rng.uniform(*spec.light_elevation_deg))),
        specular_strength=float(rng.uniform(*spec.specular_strength)),
        specular_exponent=float(rng.uniform(*spec.specular_exponent)),
        texture=str(rng.choice(TEXTURES, p=weights / weights.sum())),
        texture_contrast=float(rng.uniform(*spec.texture_contrast)),
        texture_period_px=float(rng.uniform(*spec.texture_period_px)),
        mark_period_px=float(rng.uniform(*spec.mark_period_px)),
        shadow_strength=float(rng.uniform(*spec.shadow_strength)) if shadowed else 0.0,
        shadow_offset_px=float(rng.uniform(*spec.shadow_offset_px)),
        shadow_softness_px=float(rng.uniform(*spec.shadow_softness_px)),
        uneven_light=float(rng.uniform(*spec.uneven_light)),
        vignetting=float(rng.uniform(*spec.vignetting)),
        background_texture_levels=float(rng.uniform(*spec.background_texture_levels)),
        specks=int(rng.integers(spec.specks[0], spec.specks[1] + 1)),
        exposure_gain=float(rng.uniform(*spec.exposure_gain)),
        gamma=float(rng.uniform(*spec.gamma)),
        blur_sigma_px=float(rng.uniform(*spec.blur_sigma_px)),
        read_noise_sd=float(rng.uniform(*spec.read_noise_sd)),
        shot_noise_gain=float(rng.uniform(*spec.shot_noise_gain)),
        seed=int(rng.integers(2**31)),
    )


@dataclass(frozen=True)
class SurfacePoints:
    """The visible cable pixels and where on their cable's surface each one lies."""

    rows: np.ndarray
    cols: np.ndarray
    cable: np.ndarray  # which cable
    arc_px: np.ndarray  # arc length along it
    u: np.ndarray  # signed distance from the centreline / radius, in [-1, 1]
    normal_xy: np.ndarray  # (P, 2) the centreline's unit normal in the image (u > 0 side)
    alpha: np.ndarray  # pixel coverage at the cable's rim (anti-aliasing)


def surface_points(view: RenderedView, cables: Sequence[CableDrawing], px_per_m: float) -> SurfacePoints:
    """Each visible cable pixel's place on its cable, from the z-buffer's cable index and arc length.

    The centreline is densified exactly as the renderer does, so its arc lengths are the z-buffer's.
    """
    rows, cols = np.nonzero(view.cable_index >= 0)
    cable = view.cable_index[rows, cols].astype(np.int64)
    arc = view.arc_length_px[rows, cols].astype(np.float64)
    u, normal, alpha = np.zeros(len(rows)), np.zeros((len(rows), 2)), np.zeros(len(rows))
    for k, drawing in enumerate(cables):
        chosen = cable == k
        if not chosen.any():
            continue
        heights = np.asarray(drawing.height_m, np.float64)
        radii = np.broadcast_to(np.asarray(drawing.radius_px, np.float64), heights.shape)
        dense = densify_centreline(np.column_stack([np.asarray(drawing.points_px, np.float64), heights * px_per_m, radii]))
        line, radius = dense[:, :2], dense[:, 3]
        line_arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(line, axis=0), axis=1))])
        tangent = np.gradient(line, axis=0)
        s = arc[chosen]
        centre = np.column_stack([np.interp(s, line_arc, line[:, 0]), np.interp(s, line_arc, line[:, 1])])
        t = np.column_stack([np.interp(s, line_arc, tangent[:, 0]), np.interp(s, line_arc, tangent[:, 1])])
        t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-9)
        n = np.column_stack([-t[:, 1], t[:, 0]])
        offset = np.column_stack([cols[chosen], rows[chosen]]) - centre
        r = np.maximum(np.interp(s, line_arc, radius), 0.5)
        u[chosen] = np.clip((offset * n).sum(1) / r, -1.0, 1.0)
        normal[chosen] = n
        alpha[chosen] = np.clip(r + 0.5 - np.linalg.norm(offset, axis=1), 0.0, 1.0)
    return SurfacePoints(rows, cols, cable, arc, u, normal, alpha)


def paint(view: RenderedView, cables: Sequence[CableDrawing], look: Look, *, px_per_m: float, camera_height_m: float) -> np.ndarray:
    """The (H, W) uint8 image of a rendered view in `look` (deterministic: the look carries its seed)."""
    rng = np.random.default_rng(look.seed)
    shape = view.image.shape
    image = _table(shape, look, rng)
    points = surface_points(view, cables, px_per_m)
    lit = _cable_surface(points, look)
    flat = points.rows * shape[1] + points.cols
    image.flat[flat] = points.alpha * lit + (1 - points.alpha) * image.flat[flat]
    if look.shadow_strength > 0:
        image *= 1.0 - look.shadow_strength * _shadow(view, look, px_per_m, camera_height_m)
    image *= _illumination(shape, look, rng)
    if look.blur_sigma_px > 0:
        image = cv2.GaussianBlur(image, (0, 0), look.blur_sigma_px)
    image = np.clip(image * look.exposure_gain, 0.0, 255.0)
    image = 255.0 * (image / 255.0) ** look.gamma
    variance = look.read_noise_sd**2 + look.shot_noise_gain * image
    image = image + rng.normal(0.0, 1.0, shape) * np.sqrt(variance)
    return np.clip(np.rint(image), 0, 255).astype(np.uint8)


def _cable_surface(points: SurfacePoints, look: Look) -> np.ndarray:
    """Blinn-Phong on the cylinder's cross-section normal, times the surface texture."""
    u = points.u
    normal = np.column_stack([u * points.normal_xy[:, 0], u * points.normal_xy[:, 1], np.sqrt(1 - u**2)])
    el, az = look.light_elevation_rad, look.light_azimuth_rad
    light = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    half = light + [0.0, 0.0, 1.0]
    half /= np.linalg.norm(half)
    diffuse = np.clip(normal @ light, 0.0, 1.0)
    specular = np.clip(normal @ half, 0.0, 1.0) ** look.specular_exponent
    albedo = np.asarray(look.cable_levels)[points.cable]
    texture = surface_texture(look.texture, points.arc_px, u, look)
    return albedo * (look.ambient + (1 - look.ambient) * diffuse) * texture + 255.0 * look.specular_strength * specular


def surface_texture(texture: str, arc_px: np.ndarray, u: np.ndarray, look: Look) -> np.ndarray:
    """Brightness factor in [1 - contrast, 1] at arc length `arc_px` and cross-section position `u`."""
    around = np.arcsin(u) / np.pi  # -0.5 .. 0.5: the visible half of the circumference
    along = arc_px / look.texture_period_px
    if texture == "matte":
        pattern = np.zeros_like(u)
    elif texture == "braided":  # two helices crossing: a woven diamond pattern
        pattern = 0.5 - 0.5 * np.cos(2 * np.pi * (along + around)) * np.cos(2 * np.pi * (along - around))
    elif texture == "twisted":  # one helix of strands, dark grooves between them
        pattern = (0.5 - 0.5 * np.cos(2 * np.pi * (along + 2 * around))) ** 2
    elif texture == "striped":
        pattern = 0.5 - 0.5 * np.cos(2 * np.pi * _STRIPES * around)
    elif texture == "printed":
        pattern = ((arc_px / look.mark_period_px) % 1.0 < _MARK_LENGTH_SHARE) & (np.abs(u) < 0.8)
    else:
        raise ValueError(f"unknown cable texture {texture!r}; expected one of {TEXTURES}")
    return 1.0 - look.texture_contrast * pattern


def _table(shape: tuple[int, int], look: Look, rng: np.random.Generator) -> np.ndarray:
    """The table: its level, a smooth grain and small specks brighter or darker than it."""
    height, width = shape
    grain = cv2.resize(rng.normal(0.0, 1.0, (height // 8, width // 8)).astype(np.float32), (width, height), interpolation=cv2.INTER_CUBIC)
    fine = cv2.GaussianBlur(rng.normal(0.0, 1.0, shape).astype(np.float32), (0, 0), 1.0)
    texture = grain / max(float(grain.std()), 1e-6) + 0.5 * fine / max(float(fine.std()), 1e-6)
    table = look.background_level + look.background_texture_levels * texture / 1.5
    for _ in range(look.specks):
        centre = (float(rng.uniform(0, width)), float(rng.uniform(0, height)))
        radius = float(rng.uniform(0.5, 1.8))
        level = look.background_level + float(rng.choice([-1.0, 1.0]) * rng.uniform(20.0, 90.0))
        cv2.circle(table, (int(round(centre[0] * 16)), int(round(centre[1] * 16))), int(round(radius * 16)), level, -1, cv2.LINE_AA, 4)
    return np.clip(table, 0.0, 255.0).astype(np.float32)


def _shadow(view: RenderedView, look: Look, px_per_m: float, camera_height_m: float) -> np.ndarray:
    """(H, W) share of full shadow: where a higher, other stretch of cable lies toward the light.

    The height map is shifted by the shadow offset toward the light; a pixel is shadowed by what
    then lies over it, when that is another cable or another stretch of the same cable (not its own flank).
    """
    height_px = ((camera_height_m - view.depth_m) * px_per_m).astype(np.float32)
    dx, dy = look.shadow_offset_px * np.cos(look.light_azimuth_rad), look.shadow_offset_px * np.sin(look.light_azimuth_rad)
    shift = np.float32([[1, 0, dx], [0, 1, dy]])  # output(p) = input(p + d): what lies toward the light
    size = (height_px.shape[1], height_px.shape[0])
    flags = cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP
    caster = cv2.warpAffine(height_px, shift, size, flags=flags, borderMode=cv2.BORDER_REPLICATE)
    caster_cable = cv2.warpAffine(view.cable_index.astype(np.float32), shift, size, flags=flags, borderValue=-1)
    caster_arc = cv2.warpAffine(np.nan_to_num(view.arc_length_px, nan=-1e6), shift, size, flags=flags, borderValue=-1e6)
    own_arc = np.nan_to_num(view.arc_length_px, nan=-1e6)
    other = (caster_cable != view.cable_index) | (np.abs(caster_arc - own_arc) > 4 * look.shadow_offset_px + 8)
    depth_share = np.clip((caster - height_px) / 4.0, 0.0, 1.0)  # a strand 4 px or more above casts full shadow
    shade = np.where(other & (caster_cable >= 0), depth_share, 0.0).astype(np.float32)
    return np.clip(cv2.GaussianBlur(shade, (0, 0), look.shadow_softness_px), 0.0, 1.0)


def _illumination(shape: tuple[int, int], look: Look, rng: np.random.Generator) -> np.ndarray:
    """Light reaching each pixel: a smooth random field losing up to `uneven_light`, times vignetting."""
    height, width = shape
    field = cv2.resize(rng.uniform(0.0, 1.0, (3, 3)).astype(np.float32), (width, height), interpolation=cv2.INTER_CUBIC)
    field = (field - field.min()) / max(float(field.max() - field.min()), 1e-6)
    rows, cols = np.mgrid[0:height, 0:width].astype(np.float32)
    centre = np.array([width, height], np.float32) / 2 + rng.normal(0.0, 0.1, 2).astype(np.float32) * [width, height]
    radius = np.hypot(cols - centre[0], rows - centre[1]) / np.hypot(width / 2, height / 2)
    return (1.0 - look.uneven_light * (1.0 - field)) * np.clip(1.0 - look.vignetting * radius**2, 0.0, 1.0)
