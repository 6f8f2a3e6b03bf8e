"""
Matplotlib figures (PNG, no display needed) of one or more runs overlaid.

Every figure has labelled axes with units, a title that says what it shows, and a legend
naming each run (observer).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

COLORS = {'ftdob': 'tab:red', 'ftdob_sign': 'tab:purple', 'ldob': 'tab:blue',
          'eso': 'tab:green', 'none': 'tab:gray'}


def _color(label, i):
    return COLORS.get(str(label).split()[0], f'C{i % 10}')


def _save(fig, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def overlay(runs, key: str, path, *, title: str, ylabel: str, true_key: str | None = None,
            xlim=None) -> Path | None:
    """
    Plot attribute ``key`` (t on x) of each RunSeries in ``runs``, overlaid.

    ``true_key`` adds the first run's attribute of that name as a black dashed 'true' line
    (e.g. the true disturbance under the estimates). Runs without the data are skipped;
    returns None if no run has it.
    """
    have = [r for r in runs if getattr(r, key) is not None]
    if not have:
        return None
    fig, ax = plt.subplots(figsize=(8, 4))
    if true_key is not None and getattr(have[0], true_key) is not None:
        ax.plot(have[0].t, getattr(have[0], true_key), 'k--', lw=1.2,
                label='true' if len(have) == 1 else f'true (of the {have[0].label} run)')
    for i, run in enumerate(have):
        ax.plot(run.t, getattr(run, key), lw=1.0, color=_color(run.label, i), label=run.label)
    ax.set_xlabel('time t [s]')
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    if xlim:
        ax.set_xlim(*xlim)
        import numpy as np
        lo, hi = np.inf, -np.inf
        for run in have + ([have[0]] if true_key else []):
            for key_ in ([key] + ([true_key] if true_key else [])):
                v = getattr(run, key_)
                if v is None:
                    continue
                m = (run.t >= xlim[0]) & (run.t <= xlim[1])
                if m.any():
                    lo, hi = min(lo, float(np.min(v[m]))), max(hi, float(np.max(v[m])))
        if np.isfinite(lo) and np.isfinite(hi):
            pad = 0.05 * (hi - lo) or 1.0
            ax.set_ylim(lo - pad, hi + pad)
    ax.grid(True, alpha=0.3)
    ax.legend(loc='best')
    return _save(fig, path)


def standard_set(runs, out_dir, prefix: str = '') -> list:
    """The four comparison figures of ``ftdob analyze --plot``; returns the paths written."""
    out_dir = Path(out_dir)
    p = f'{prefix}_' if prefix else ''
    made = [
        overlay(runs, 'e', out_dir / f'{p}tracking_error.png',
                title='Tracking error e = x1 - x1d', ylabel='tracking error e [rad]'),
        overlay(runs, 'd_hat', out_dir / f'{p}disturbance_estimate.png', true_key='d',
                title='Disturbance estimate d_hat against the true lumped disturbance d',
                ylabel='lumped disturbance [rad/s^2]'),
        overlay(runs, 'est_error', out_dir / f'{p}estimation_error.png',
                title='Estimation error d_hat - d', ylabel='estimation error [rad/s^2]'),
        overlay(runs, 'u', out_dir / f'{p}control_input.png', title='Control input u',
                ylabel='control input u [V]'),
    ]
    return [m for m in made if m is not None]
