"""Figures of a track (path over the first frame, speed over time) and the annotated video."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from featherstar.figures import pyplot, save_figure
from featherstar.io import atomic_path
from featherstar.track import require
from featherstar.track.link import OK


def _figure(**kw):
    plt = pyplot()
    return plt, plt.subplots(**kw)


def plot_path_on_frame(ds: xr.Dataset, first_frame: np.ndarray, path: Path) -> Path:
    """The tracked path (pixels) drawn over the first frame (H, W, 3) BGR; lost frames leave gaps."""
    plt, (fig, ax) = _figure(figsize=(8, 8 * first_frame.shape[0] / first_frame.shape[1] + 0.6))
    ax.imshow(first_frame[:, :, ::-1])
    ax.plot(ds["u"].values, ds["v"].values, "-", color="tab:red", lw=1.5, label="tracked centre")
    ok = np.flatnonzero(ds["quality"].values == OK)
    ax.plot(ds["u"].values[ok[0]], ds["v"].values[ok[0]], "o", color="tab:green", label="start")
    ax.plot(ds["u"].values[ok[-1]], ds["v"].values[ok[-1]], "s", color="tab:blue", label="end")
    ax.set_title(f"{ds.attrs['detector']} track, {ds.attrs['frames_lost']} of {ds.sizes['time']} frames lost")
    ax.set_axis_off()
    ax.legend(loc="upper right", fontsize=8)
    return save_figure(fig, path, dpi=100, tight=False, bbox_inches="tight", format="png")


def plot_speed(ds: xr.Dataset, path: Path) -> Path:
    """Smoothed speed [mm/s] over time [s]; tracked-but-lost frames marked along the bottom."""
    plt, (fig, ax) = _figure(figsize=(7, 3.5))
    t = ds["time"].values
    ax.plot(t, 1e3 * ds["speed"].values, color="tab:blue",
            label=f"Savitzky-Golay, {ds.attrs['savgol_window_s']:.2f} s window")
    lost = ds["quality"].values != OK
    if lost.any():
        ax.plot(t[lost], np.zeros(lost.sum()), "|", color="tab:red", ms=10, label="lost frames")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("speed [mm/s]")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return save_figure(fig, path, dpi=100, tight=False, bbox_inches="tight", format="png")


def annotate(video: str | Path, ds: xr.Dataset, path: Path) -> Path:
    """Write ``path`` (H.264 .mp4): the video with the tracked centre, heading and flag drawn."""
    cv2 = require("cv2")
    iio = require("imageio_ffmpeg")
    from featherstar.track.video import frames, probe

    info, _ = probe(video)
    fps = 1.0 / ds.attrs["frame_interval_s"]
    by_frame = {int(f): k for k, f in enumerate(ds["frame"].values)}
    u, v, h, q = (ds[k].values for k in ("u", "v", "heading", "quality"))
    names = ds["quality"].attrs["flag_meanings"].split()
    with atomic_path(path) as tmp:
        writer = iio.write_frames(str(tmp), (info.width, info.height), fps=fps, pix_fmt_in="bgr24",
                                  codec="libx264", macro_block_size=1, ffmpeg_log_level="error",
                                  output_params=["-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-f", "mp4"])
        writer.send(None)
        for i, t, frame in frames(video, ds.attrs["start_at_s"]):
            k = by_frame.get(i)
            if k is not None:
                if q[k] == OK:
                    c = (round(u[k]), round(v[k]))
                    cv2.circle(frame, c, 6, (0, 0, 255), 2)
                    if np.isfinite(h[k]):
                        a = np.radians(h[k])  # world heading; image rows grow downward
                        cv2.arrowedLine(frame, c, (int(c[0] + 40 * np.cos(a)), int(c[1] - 40 * np.sin(a))),
                                        (0, 255, 255), 2)
                text = f"t={t:.3f} s  {names[q[k]]}"
                cv2.putText(frame, text, (10, 30), cv2.FONT_HERSHEY_SIMPLEX, 0.8, (0, 0, 255), 2)
            writer.send(np.ascontiguousarray(frame))
        writer.close()
    return path
