"""What a closed-loop run gives: its signals, sampled at the controller's rate.

As python-control's ``TimeResponseData``, a :class:`Response` is a table (:meth:`Response.to_pandas`, indexed by
time) and draws itself (:meth:`Response.plot`, returning the figure).

Examples
--------
>>> import numpy as np
>>> response = Response(np.arange(3) * 1e-3, {"body_displacement": np.array([0.0, 1e-3, 2e-3])})
>>> float(response["body_displacement"][-1])
0.002
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .errors import UserError
from .tables import import_pandas

__all__ = ["Response"]


@dataclass(frozen=True)
class Response:
    """The signals of one closed-loop run, sampled at the controller's rate.

    Attributes
    ----------
    time : ndarray
        Sample times, s.
    signals : dict of str to ndarray
        Every recorded signal by name.
    derivatives : dict of str to str
        For a signal whose time derivative the model gives, the name of that signal.
    substeps : int or None
        The RK4 sub-steps per sample the run was integrated with.
    notes : tuple of str
        What the run had to do or could not (a rerun with a finer sub-step).
    """

    time: np.ndarray
    signals: dict[str, np.ndarray]
    derivatives: dict[str, str] = field(default_factory=dict)
    substeps: int | None = None
    notes: tuple[str, ...] = ()

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.signals[name]
        except KeyError:
            raise UserError(f"no signal '{name}' in this response; signals: {', '.join(self.signals)}") from None

    def derivative(self, name: str) -> np.ndarray | None:
        """The model's own time derivative of ``name``, or ``None`` if it has none."""
        other = self.derivatives.get(name)
        return None if other is None else self.signals[other]

    def to_pandas(self):
        """The signals as a ``pandas.DataFrame`` indexed by ``time`` (s), one column per signal, as
        python-control's ``TimeResponseData.to_pandas``.

        Raises
        ------
        UserError
            pandas is not installed (``pip install pandas``).
        """
        pandas = import_pandas("Response.to_pandas()")
        return pandas.DataFrame(self.signals, index=pandas.Index(self.time, name="time"))

    def plot(self, signals: str | Sequence[str] | None = None, *, ax: Sequence | None = None,
             label: str | None = None, title: str = ""):
        """Time histories: each signal of ``signals`` (default: all) against time, one axis each.

        Parameters
        ----------
        signals : str or sequence of str, optional
            The signals to draw, by name.
        ax : sequence of matplotlib Axes, optional
            One per signal, to draw on (another response's figure's ``axes``: the runs overlaid, each line
            in the next of :func:`mrcontrol.plotting.line_styles`); default: a new figure.
        label : str, optional
            The lines' legend entry (a design's name).
        title : str, optional

        Returns
        -------
        matplotlib.figure.Figure
            In a notebook it shows itself; ``figure.savefig(path)`` writes it.

        Examples
        --------
        >>> import numpy as np
        >>> response = Response(np.arange(3) * 1e-3, {"x": np.zeros(3), "y": np.ones(3)})
        >>> figure = response.plot("y", label="passive")
        >>> figure = Response(response.time, {"y": np.full(3, 2.0)}).plot("y", ax=figure.axes, label="skyhook")
        >>> [line.get_ydata().tolist() for line in figure.axes[0].lines]
        [[1.0, 1.0, 1.0], [2.0, 2.0, 2.0]]
        """
        from matplotlib.figure import Figure

        from .plotting import line_styles

        names = [signals] if isinstance(signals, str) else list(signals or self.signals)
        unknown = [name for name in names if name not in self.signals]
        if unknown:
            raise UserError(f"no signal '{unknown[0]}' in this response; signals: {', '.join(self.signals)}",
                            parameter="signals")
        if ax is None:
            figure = Figure(figsize=(8.0, 0.6 + 1.8 * len(names)), layout="constrained")
            axes = list(figure.subplots(len(names), 1, sharex=True, squeeze=False)[:, 0])
        else:
            axes = list(ax)
            if len(axes) != len(names):
                raise UserError(f"ax: {len(axes)} axes for {len(names)} signals", parameter="ax")
            figure = axes[0].get_figure()
        for axis, name in zip(axes, names):
            count = len(axis.lines)
            axis.plot(self.time, self.signals[name], label=label, linewidth=1.0, **line_styles(count + 1)[count])
            axis.set_ylabel(name, fontsize=8)
            axis.grid(True, alpha=0.3)
            if label is not None:
                axis.legend(fontsize=7)
        axes[-1].set_xlabel("time (s)")
        if title:
            figure.suptitle(title, fontsize=10)
        return figure
