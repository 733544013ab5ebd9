"""The ``render_mode="human"`` window: one matplotlib figure showing successive RGB frames.

It shows whatever uint8 [H, W, 3] image it is given (in the env, :func:`dogwalk_env.render.render_rgb`'s);
matplotlib is imported only when a viewer is made.
"""

from __future__ import annotations

import os
import sys
from typing import Any

import numpy as np

_DPI = 100.0  # matplotlib's default: one figure inch per 100 image pixels, so one screen pixel per image pixel
_NON_INTERACTIVE_BACKENDS = frozenset({"agg", "cairo", "pdf", "pgf", "ps", "svg", "template"})  # matplotlib's


class HumanViewer:
    """One matplotlib window showing successive RGB frames (``render_mode="human"``).

    Raises RuntimeError at construction when no display is available or matplotlib is missing.
    """

    def __init__(self, title: str = "dogwalk_env") -> None:
        if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            raise RuntimeError(
                "render_mode='human' needs a display, but neither DISPLAY nor WAYLAND_DISPLAY is set; "
                "run in a desktop session (or under xvfb-run), or use render_mode='rgb_array'"
            )
        try:
            import matplotlib
            import matplotlib.pyplot as plt
        except ImportError as exc:
            raise RuntimeError(
                "render_mode='human' needs matplotlib: pip install matplotlib (or, from the repository's folder, "
                'pip install -e ".[viz]")'
            ) from exc
        backend = str(matplotlib.get_backend()).lower()
        if backend in _NON_INTERACTIVE_BACKENDS:
            raise RuntimeError(
                f"render_mode='human' needs an interactive matplotlib backend and a display, but the backend is "
                f"'{backend}'; install a GUI toolkit (e.g. tkinter or PyQt) or set MPLBACKEND, "
                "or use render_mode='rgb_array'"
            )
        self._plt: Any = plt
        self._title = title
        self._fig: Any = None
        self._image: Any = None

    def show(self, rgb: np.ndarray) -> None:
        """Show ``rgb`` (uint8 [H, W, 3]) in the window, creating or re-creating it when needed."""
        rgb = np.asarray(rgb)
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            raise ValueError(f"rgb must be a uint8 array of shape [H, W, 3], got {rgb.dtype} {rgb.shape}")
        plt = self._plt
        height, width = rgb.shape[:2]
        if self._fig is None or not plt.fignum_exists(self._fig.number):
            self._fig = plt.figure(self._title, figsize=(width / _DPI, height / _DPI), dpi=_DPI)
            ax = self._fig.add_axes((0.0, 0.0, 1.0, 1.0))
            ax.set_axis_off()
            self._image = ax.imshow(rgb, interpolation="nearest")
            plt.show(block=False)
        else:
            if self._image.get_array().shape[:2] != (height, width):
                self._image.set_extent((-0.5, width - 0.5, height - 0.5, -0.5))
                self._image.axes.set_xlim(-0.5, width - 0.5)
                self._image.axes.set_ylim(height - 0.5, -0.5)
            self._image.set_data(rgb)
        self._fig.canvas.draw_idle()
        self._fig.canvas.flush_events()

    def close(self) -> None:
        """Close the window (no-op when none is open)."""
        if self._fig is not None:
            self._plt.close(self._fig)
        self._fig = None
        self._image = None

    def __enter__(self) -> HumanViewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
