"""Pictures of what the fleet believes: fleet TPM and uncertainty maps with the AUVs,
their sonar footprints, communication links and the (true) targets drawn on top.

Matplotlib renders off-screen (Agg) so this works on headless machines; ``save_gif``
turns an episode into an animated GIF.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

import numpy as np

from benchmark import belief


class Renderer:
    """Draws frames of one env; holds a single figure for the env's lifetime."""

    def __init__(self, env) -> None:
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        self.env = env
        self._plt = plt
        self.fig, self.axes = plt.subplots(1, 2, figsize=(9.6, 5.4), dpi=80)
        self.fig.subplots_adjust(left=0.06, right=0.93, bottom=0.16, top=0.88, wspace=0.3)
        self.canvas = FigureCanvasAgg(self.fig)
        self._window = None
        self._images = [None, None]
        self._legend_drawn = False

    def draw(self) -> np.ndarray:
        env, cfg = self.env, self.env.cfg
        maps = env.agent_maps()
        q_fleet = maps["log_odds"].mean(axis=0)
        tpm, unc = belief.target_probability(q_fleet), belief.uncertainty(q_fleet)
        pos, heading = env.auv_poses()
        targets = env.target_positions()
        adj = env.neighbour_matrix()
        extent = (0, cfg.area_width, 0, cfg.area_height)
        from matplotlib.lines import Line2D

        for i, (ax, image, title, cmap) in enumerate((
            (self.axes[0], tpm, "fleet target probability (TPM)", "magma"),
            (self.axes[1], unc, "fleet uncertainty", "viridis"),
        )):
            ax.clear()
            self._images[i] = ax.imshow(image, origin="lower", extent=extent, vmin=0, vmax=1, cmap=cmap,
                                        interpolation="nearest")
            if not self._legend_drawn:  # colour bars once: the maps share [0, 1] for the whole episode
                self.fig.colorbar(self._images[i], ax=ax, fraction=0.046, pad=0.03)
            for j, k in zip(*np.nonzero(np.triu(adj))):
                ax.plot(pos[[j, k], 0], pos[[j, k], 1], color="white", lw=0.6, alpha=0.6)
            for p in pos:
                ax.add_patch(self._plt.Circle(p, cfg.sonar_radius, fill=False, color="cyan", lw=0.8, alpha=0.8))
            ax.quiver(pos[:, 0], pos[:, 1], np.cos(heading), np.sin(heading), color="cyan", scale=25, width=0.006)
            ax.scatter(targets[:, 0], targets[:, 1], marker="x", color="red", s=40)
            ax.set_xlim(0, cfg.area_width)
            ax.set_ylim(0, cfg.area_height)
            ax.set_title(title, fontsize=10)
            ax.set_xticks([0, cfg.area_width])
            ax.set_yticks([0, cfg.area_height])
            ax.tick_params(labelsize=7)
            ax.set_xlabel("x (m)", fontsize=7, labelpad=-6)
            ax.set_ylabel("y (m)", fontsize=7, labelpad=-12)
        if not self._legend_drawn:
            handles = [Line2D([], [], marker=">", color="cyan", ls="", label="AUV (arrow: heading)"),
                       Line2D([], [], marker="o", mfc="none", color="cyan", ls="", ms=10,
                              label=f"sonar footprint (R_s = {cfg.sonar_radius:g} m)"),
                       Line2D([], [], color="white", mec="grey", lw=1.2, label="communication link"),
                       Line2D([], [], marker="x", color="red", ls="", label="target (true position)")]
            leg = self.fig.legend(handles=handles, loc="lower center", ncol=4, fontsize=8, frameon=True,
                                  bbox_to_anchor=(0.47, 0.0))
            leg.get_frame().set_facecolor("0.85")
            self._legend_drawn = True
        m = env.metrics()
        caption = getattr(env, "render_caption", None)  # what the frames show, e.g. the method (save_gif)
        self.fig.suptitle(
            (f"{caption}   " if caption else "") +
            f"t = {env.t}   exploration {m['exploration_rate']:.3f}   uncertainty {m['uncertainty']:.1f}   "
            f"targets detected {int(m['targets_detected'])}/{cfg.n_targets}",
            fontsize=10,
        )
        self.canvas.draw()
        return np.asarray(self.canvas.buffer_rgba())[..., :3].copy()

    def show(self, frame: np.ndarray) -> None:
        """``human`` mode: an interactive window when a display exists."""
        if self._window is None:
            self._window = self._plt.figure("auv_search_v2")
        self._window.clf()
        self._window.figimage(frame)
        self._plt.pause(0.001)

    def close(self) -> None:
        self._plt.close(self.fig)
        if self._window is not None:
            self._plt.close(self._window)


def save_gif(
    env,
    policy: Callable[[dict], dict] | Any,
    path: str | Path,
    *,
    seed: int = 0,
    every: int = 5,
    fps: int = 10,
    on_reset: Callable[[], None] | None = None,
    caption: str | None = None,
) -> Path:
    """Run one episode of ``policy`` and write every ``every``-th frame to an animated GIF at
    ``path`` (written to a temp file, then renamed).

    ``policy`` is either a function of the observations returning the actions, or a policy
    object of the suite's protocol (``reset(env, seed)`` and ``act(obs)``: a heuristic, a
    plug-in, a loaded learner), which is reset on the fresh episode. ``on_reset`` runs right
    after ``env.reset``, for function policies that read the fresh episode; ``caption`` (the
    method, say) heads every frame.
    """
    from PIL import Image

    if env.render_mode != "rgb_array":
        raise ValueError("save_gif needs an env made with render_mode='rgb_array'")
    path = Path(path)
    env.render_caption = caption
    obs, _ = env.reset(seed=seed)
    if hasattr(policy, "act"):  # the suite's policy protocol
        if hasattr(policy, "reset"):
            policy.reset(env, seed)
        step = policy.act
    elif callable(policy):
        step = policy
    else:
        raise TypeError(f"save_gif: policy must be a function of the observations or have act(obs); got "
                        f"{type(policy).__name__}")
    if on_reset is not None:
        on_reset()
    frames = [env.render()]
    while env.agents:
        obs, *_ = env.step(step(obs))
        if env.t % every == 0 or not env.agents:
            frames.append(env.render())
    images = [Image.fromarray(f) for f in frames]
    tmp = path.with_suffix(".tmp.gif")
    path.parent.mkdir(parents=True, exist_ok=True)
    images[0].save(tmp, save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0)
    tmp.replace(path)
    return path
