"""A stereo depth camera's errors on a ray-cast partial view (RealSense D4xx-like, structured light alike).

Applied in the camera frame to every rendered pixel, with the view's own random stream:
- axial noise, Gaussian with sigma(z) = 0.0012 + 0.0019 (z - 0.4)^2 metres (the quadratic depth-noise
  model of Nguyen, Izadi and Lovell, 3DIMPVT 2012, which stereo cameras of this class follow in shape);
- disparity quantisation: depth snapped to steps of z^2 q / (f b), sub-pixel q = 0.08 px, baseline b =
  0.05 m, focal f in pixels;
- edge dropout: pixels whose 3 x 3 neighbourhood spans more than 2% of their depth (object borders,
  where stereo matching fails) are lost with probability 0.7, and a third of the kept border pixels
  become flying pixels (depth between theirs and the farthest neighbour's);
- 2% speckle dropout anywhere.
Points keep the instance and part of the surface their ray hit, as a segmenter's masks would give them.
"""

from __future__ import annotations

import numpy as np

from compass_perception.benchmark.render import IMAGE_HEIGHT, IMAGE_WIDTH, PartialView

SIGMA_0, SIGMA_2, SIGMA_Z0 = 0.0012, 0.0019, 0.4
SUBPIXEL, BASELINE = 0.08, 0.05
EDGE_REL, EDGE_DROP, FLYING, SPECKLE = 0.02, 0.7, 1 / 3, 0.02


def apply_sensor_noise(view: PartialView, rng: np.random.Generator) -> tuple[PartialView, np.ndarray]:
    """(noisy view, indices of the kept points into `view`'s arrays)."""
    world_to_cam = np.linalg.inv(view.camera)
    cam = view.points @ world_to_cam[:3, :3].T + world_to_cam[:3, 3]
    z = cam[:, 2]
    depth = np.full(IMAGE_HEIGHT * IMAGE_WIDTH, np.nan)
    depth[view.pixel] = z
    img = depth.reshape(IMAGE_HEIGHT, IMAGE_WIDTH)
    pad = np.pad(img, 1, constant_values=np.nan)
    windows = np.stack([pad[r:r + IMAGE_HEIGHT, c:c + IMAGE_WIDTH] for r in range(3) for c in range(3)])
    far = np.where(np.isnan(windows), np.inf, windows).max(0)  # a missing neighbour (background) is far
    near = np.where(np.isnan(windows), np.inf, windows).min(0)
    span = far.reshape(-1)[view.pixel] - near.reshape(-1)[view.pixel]  # near is finite: the pixel itself
    edge = span > EDGE_REL * z
    u = rng.random(len(z))
    keep = ~((edge & (u < EDGE_DROP)) | (rng.random(len(z)) < SPECKLE))
    flying = edge & keep & (rng.random(len(z)) < FLYING)
    far_px = far.reshape(-1)[view.pixel]
    far_px = np.where(np.isfinite(far_px), far_px, z * 1.05)
    z_new = z.copy()
    z_new[flying] += rng.random(int(flying.sum())) * (far_px[flying] - z[flying])
    z_new += rng.normal(0.0, SIGMA_0 + SIGMA_2 * (z_new - SIGMA_Z0) ** 2)
    step = z_new**2 * SUBPIXEL / (view.intrinsics[0] * BASELINE)
    z_new = np.round(z_new / step) * step
    cam = cam * (z_new / z)[:, None]
    pts = cam @ view.camera[:3, :3].T + view.camera[:3, 3]
    idx = np.flatnonzero(keep)
    noisy = PartialView(pts[idx], view.instance[idx], view.part[idx], view.camera, view.intrinsics, view.pixel[idx])
    return noisy, idx
