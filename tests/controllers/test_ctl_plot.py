"""The flight plot: four panels, a PNG written, batches refused."""

import numpy as np
import pytest

from flatpilot.control import SE3Controller
from flatpilot.errors import InvalidInput
from flatpilot.sim import Hover, simulate
from flatpilot.vehicles import Quadrotor, preset
from flatpilot.viz.flight import plot_flight


def test_plot_writes_a_png_with_the_four_panels(tmp_path):
    p = preset("crazyflie")
    quad = Quadrotor(p)
    x0 = np.stack([quad.hover_state([0.2, 0, 1.0]), quad.hover_state([0, 0.2, 1.0])])
    res = simulate(quad, SE3Controller(p), Hover([0, 0, 1.0]), duration=0.5, initial_state=x0)
    fig = res.plot(tmp_path / "flight.png", title="hover", rotor_limits=(0.0, p.rotor_thrust_max))
    assert (tmp_path / "flight.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    titles = [ax.get_title() for ax in fig.axes]
    assert titles == ["position and reference", "position error", "attitude error function Psi", "rotor thrusts"]
    np.testing.assert_allclose(fig.axes[0].lines[0].get_ydata(), res.positions[:, 0, 0])
    with pytest.raises(InvalidInput, match="vehicle"):
        plot_flight(res)


@pytest.mark.parametrize("title", [None, "hover"])
def test_fixed_margins_keep_every_label_inside_the_figure(title):
    """The four panels are laid out with fixed margins (no layout engine): nothing drawn, tick
    labels of the log axis and the title included, reaches beyond the figure."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    p = preset("crazyflie")
    quad = Quadrotor(p)
    res = simulate(quad, SE3Controller(p), Hover([0, 0, 1.0]), duration=0.5, initial_state=quad.hover_state([0.2, 0, 1.0]))
    fig = res.plot(title=title, rotor_limits=(0.0, p.rotor_thrust_max))
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    tight, (width, height) = fig.get_tightbbox(canvas.get_renderer()), fig.get_size_inches()
    assert tight.x0 >= 0 and tight.y0 >= 0 and tight.x1 <= width and tight.y1 <= height
