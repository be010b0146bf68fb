"""The evaluation's animation: one episode's arm with and without the exoskeleton, side by side.

``episode_frames(ep, physics, n_frames, size)`` draws the first ``n_frames`` steps of an ``Episode``
as RGB uint8 frames of ``size`` (width, height) px, laid out top to bottom:

- a header: the controller, the recording and the time stamp (s since the episode's start);
- two panels from pybullet's software renderer (``pipeline.sim.bullet``), one camera fitted to
  both arms' movement: left the arm under the controller (pose q_ref + deviation), its cables
  coloured by delivered force / F_max (colour bar in the panel), right its twin without the
  exoskeleton (q_ref + deviation_free: the same tremor, no cable force);
- traces over the animated window of the first tremor axis' angle (deg; reference, with, without
  the exoskeleton) and of its deviation from the reference, drawn up to the frame's time.

Cables are drawn between the layout's nominal anchor and attachment points: an ``Episode`` does not
hold the attachment shifts drawn for it. ``write_gif(path, frames, fps)`` writes a looping GIF with
one palette for all frames (no dithering: flat areas stay flat and compress).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from pipeline.arm import JOINTS
from pipeline.sim.exo import CableExo

WITH_RGB = (31, 119, 180)  # the arm with the exoskeleton: its trace and label
WITHOUT_RGB = (148, 60, 160)  # its twin without
REFERENCE_RGB = (150, 150, 150)
INK = (40, 40, 40)
BACKGROUND = (255, 255, 255)


def _font(px: int) -> ImageFont.ImageFont:
    try:
        return ImageFont.load_default(size=px)
    except (TypeError, OSError):  # a Pillow without FreeType: the fixed bitmap font
        return ImageFont.load_default()


@dataclass(frozen=True)
class Layout:
    """Pixel boxes of a frame of ``width`` × ``height`` (module docstring)."""

    width: int
    height: int

    @property
    def header(self) -> int:
        return max(16, round(0.055 * self.height))

    @property
    def strip(self) -> int:
        return round(0.30 * self.height)

    @property
    def panel(self) -> tuple[int, int]:
        """(width, height) of each arm panel."""
        return self.width // 2, self.height - self.header - self.strip


class _Traces:
    """The trace strip: axes and faint full traces drawn once, the bold part up to step k per frame."""

    def __init__(self, layout: Layout, t: np.ndarray, ref: np.ndarray, with_exo: np.ndarray, free: np.ndarray,
                 axis: str):
        w, h = layout.width, layout.strip
        self.font = _font(max(9, round(h / 12)))
        pad, left, right = max(3, h // 24), max(40, w // 14), max(8, w // 60)
        rows = [(ref, with_exo, free, f"{axis} angle (deg)"),
                (None, with_exo - ref, free - ref, f"{axis} - reference (deg)")]
        row_h = (h - 3 * pad) // 2
        self.boxes = [(left, pad + r * (row_h + pad), w - right, pad + r * (row_h + pad) + row_h) for r in range(2)]
        self.t0, self.t1 = float(t[0]), float(t[-1]) if t[-1] > t[0] else float(t[0]) + 1.0
        self.lines: list[list[tuple[np.ndarray, tuple[int, int, int]]]] = []
        image = Image.new("RGB", (w, h), BACKGROUND)
        draw = ImageDraw.Draw(image)
        for box, (r, a, b, title) in zip(self.boxes, rows):
            series = [s for s in (r, a, b) if s is not None]
            lo, hi = float(min(s.min() for s in series)), float(max(s.max() for s in series))
            span = max(hi - lo, 1.0)
            lo, hi = lo - 0.08 * span, hi + 0.35 * span  # headroom for the title and legend
            x0, y0, x1, y1 = box
            draw.rectangle(box, outline=(200, 200, 200))
            if lo < 0 < hi:
                yz = self._y(0.0, lo, hi, box)
                draw.line([(x0, yz), (x1, yz)], fill=(220, 220, 220))
            for value, anchor, y in ((hi, "ra", y0 + 1), (lo, "rd", y1 - 1)):
                draw.text((x0 - 3, y), f"{value:.0f}", fill=INK, font=self.font, anchor=anchor)
            draw.text((x0 + 4, y0 + 2), title, fill=INK, font=self.font)
            row = []
            for s, colour in ((r, REFERENCE_RGB), (b, WITHOUT_RGB), (a, WITH_RGB)):
                if s is None:
                    continue
                pts = np.stack([self._x(t, box), self._y(s, lo, hi, box)], axis=1)
                faint = tuple(int(c + 0.75 * (255 - c)) for c in colour)
                draw.line([tuple(p) for p in pts], fill=faint, width=1)
                row.append((pts, colour))
            self.lines.append(row)
        x = w - right - 4
        for text, colour in (("without exoskeleton", WITHOUT_RGB), ("with exoskeleton", WITH_RGB),
                             ("reference", REFERENCE_RGB)):
            draw.text((x, self.boxes[0][1] + 2), text, fill=colour, font=self.font, anchor="ra")
            x -= draw.textlength(text, font=self.font) + 12
        self.background = image
        self.line_px = max(1, h // 70)

    def _x(self, t: np.ndarray, box) -> np.ndarray:
        return box[0] + (np.asarray(t) - self.t0) / (self.t1 - self.t0) * (box[2] - box[0])

    @staticmethod
    def _y(v, lo: float, hi: float, box) -> np.ndarray:
        return box[3] - (np.asarray(v) - lo) / (hi - lo) * (box[3] - box[1])

    def draw(self, k: int) -> Image.Image:
        image = self.background.copy()
        draw = ImageDraw.Draw(image)
        for box, row in zip(self.boxes, self.lines):
            for pts, colour in row:
                if k > 0:
                    draw.line([tuple(p) for p in pts[: k + 1]], fill=colour, width=self.line_px)
            x = float(row[0][0][k, 0])
            draw.line([(x, box[1]), (x, box[3])], fill=INK, width=1)
        return image


def _colour_bar(panel: Image.Image, font) -> None:
    """A horizontal bar of the cable colours, force / F_max 0 … 1, at the panel's lower left."""
    from pipeline.sim.bullet import cable_colours

    w, h = panel.size
    bw, bh, x0 = max(60, w // 3), max(6, h // 40), max(6, w // 40)
    y0 = h - bh - max(18, h // 12)
    ramp = cable_colours(np.linspace(0.0, 1.0, bw))[None].repeat(bh, axis=0)
    panel.paste(Image.fromarray(ramp), (x0, y0))
    draw = ImageDraw.Draw(panel)
    draw.rectangle((x0 - 1, y0 - 1, x0 + bw, y0 + bh), outline=INK)
    draw.text((x0, y0 + bh + 2), "0", fill=INK, font=font)
    draw.text((x0 + bw, y0 + bh + 2), "F_max", fill=INK, font=font, anchor="ra")
    draw.text((x0, y0 - 2), "cable force", fill=INK, font=font, anchor="ld")


def episode_frames(ep: Any, physics: Any, n_frames: int, size: tuple[int, int] = (640, 480),
                   label: str | None = None) -> list[np.ndarray]:
    """The animation of the first ``n_frames`` steps of ``ep`` (module docstring).

    ``ep``: a ``pipeline.evaluate.episode.Episode``; ``physics``: the ``PhysicsConfig`` it ran with
    (cable layout, body); ``label``: the controller's name in the header (default ``ep.controller``).
    """
    from pipeline.sim.bullet import ArmScene, fit_camera  # pybullet: only where frames are drawn

    n = min(int(n_frames), ep.steps)
    if n <= 0:
        return []
    layout = Layout(*size)
    pw, ph = layout.panel
    q, q_free = ep.q_ref[:n] + ep.deviation[:n], ep.q_ref[:n] + ep.deviation_free[:n]
    exo = CableExo(physics.exo, hand_length=physics.body.hand_length)
    camera = fit_camera(np.concatenate([exo.joint_positions(q), exo.joint_positions(q_free)]), pw / ph)

    axis = ep.case.split("-")[0]
    j = JOINTS.index(axis)
    t = (np.arange(n) + 1) * ep.dt
    traces = _Traces(layout, t, *(np.degrees(a[:, j]) for a in (ep.q_ref[:n], q, q_free)), axis)
    font = _font(max(10, round(layout.header * 0.6)))
    small = _font(max(9, round(ph / 26)))
    name = label or ep.controller
    frames = []
    with ArmScene(exo, physics.body) as arm, ArmScene(exo, physics.body, show_exo=False) as twin:
        for k in range(n):
            frame = Image.new("RGB", size, BACKGROUND)
            left = Image.fromarray(arm.render(q[k], ep.forces[k], pw, ph, camera))
            _colour_bar(left, small)
            frame.paste(left, (0, layout.header))
            frame.paste(Image.fromarray(twin.render(q_free[k], None, pw, ph, camera)), (pw, layout.header))
            frame.paste(traces.draw(k), (0, layout.header + ph))
            draw = ImageDraw.Draw(frame)
            y = layout.header // 2
            draw.text((6, y), f"with exoskeleton ({name})", fill=WITH_RGB, font=font, anchor="lm")
            draw.text((pw + 6, y), "without exoskeleton", fill=WITHOUT_RGB, font=font, anchor="lm")
            draw.text((layout.width - 6, y), f"t = {t[k]:5.2f} s", fill=INK, font=font, anchor="rm")
            draw.line([(pw, layout.header), (pw, layout.header + ph)], fill=(200, 200, 200))
            draw.text((pw + 6, layout.header + ph - 4), ep.recording, fill=INK, font=small, anchor="ld")
            frames.append(np.asarray(frame))
    return frames


def write_gif(path: str | Path, frames: list[np.ndarray], fps: int) -> None:
    """A looping GIF of ``frames`` (RGB uint8) at ``fps``, one shared 255-colour palette, no dithering."""
    if not frames:
        raise ValueError("no frames to write")
    sample = np.concatenate(frames[:: max(1, len(frames) // 6)], axis=0)
    palette = Image.fromarray(sample).quantize(colors=255, method=Image.Quantize.MEDIANCUT)
    images = [Image.fromarray(f).quantize(palette=palette, dither=Image.Dither.NONE) for f in frames]
    images[0].save(path, format="GIF", save_all=True, append_images=images[1:],
                   duration=round(1000 / max(1, fps)), loop=0)
