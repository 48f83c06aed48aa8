"""Every figure family, rendered from small real runs: no legend over another axes, over a
tick or axis label or title, or over its own axes' curves; no text outside the figure."""
import numpy as np
import pytest
import yaml
from matplotlib.backends.backend_agg import FigureCanvasAgg

from thinwall_cli.plots import figures_for
from thinwall_cli.results.store import read_result

from .conftest import CONFIGS


def _overlap(a, b, pad=0.5) -> bool:
    return a.x0 < b.x1 - pad and b.x0 < a.x1 - pad and a.y0 < b.y1 - pad and b.y0 < a.y1 - pad


def _inside(a, b, pad=1.0) -> bool:
    return a.x0 >= b.x0 - pad and a.x1 <= b.x1 + pad and a.y0 >= b.y0 - pad and a.y1 <= b.y1 + pad


def _drawn_ticklabels(axis):
    """The major tick labels inside the view interval (the others are not drawn)."""
    lo, hi = sorted(axis.get_view_interval())
    tol = 1e-9 * max(abs(lo), abs(hi), 1.0)
    return [t for loc, t in zip(axis.get_majorticklocs(), axis.get_majorticklabels()) if lo - tol <= loc <= hi + tol]


def _labels(ax):
    out = [ax.title]
    for a in [ax, *ax.child_axes]:  # a secondary b_lim axis is a child
        for axis in (a.xaxis, a.yaxis):
            out += [axis.label, *_drawn_ticklabels(axis)]
    return [t for t in out if t.get_visible() and t.get_text()]


def layout_problems(fig) -> list[str]:
    r = FigureCanvasAgg(fig).get_renderer()
    fig.draw(r)
    axes = [ax for ax in fig.axes if ax.get_visible()]
    legends = [(ax, ax.get_legend()) for ax in axes if ax.get_legend()] + [(None, leg) for leg in fig.legends]
    problems = []
    for owner, leg in legends:
        box = leg.get_window_extent(r)
        name = f"legend of '{owner.get_title() or owner.get_ylabel()}'" if owner else "figure legend"
        if not _inside(box, fig.bbox):
            problems.append(f"{name} is cut by the figure edge")
        for ax in axes:
            if ax is not owner and _overlap(box, ax.bbox):
                problems.append(f"{name} covers the axes '{ax.get_title() or ax.get_ylabel()}'")
            for t in _labels(ax):
                if _overlap(box, t.get_window_extent(r)):
                    problems.append(f"{name} covers the label '{t.get_text()}'")
        if owner is not None:
            for line in owner.lines:
                xy = line.get_xydata()
                xy = xy[np.all(np.isfinite(xy), axis=1)]
                if len(xy):
                    p = line.get_transform().transform(xy)
                    if np.any((p[:, 0] > box.x0) & (p[:, 0] < box.x1) & (p[:, 1] > box.y0) & (p[:, 1] < box.y1)):
                        problems.append(f"{name} covers the curve '{line.get_label()}'")
                        break
    for ax in axes:  # everything an axes draws (ticks, labels, title, its b_lim axis)
        if not _inside(ax.get_tightbbox(r), fig.bbox, pad=2.0):
            problems.append(f"the axes '{ax.get_title() or ax.get_ylabel()}' is cut by the figure edge")
    for t in [*fig.texts, *(t for ax in axes for t in ax.texts)]:
        if t.get_visible() and t.get_text().strip() and not _inside(t.get_window_extent(r), fig.bbox, pad=2.0):
            problems.append(f"text '{t.get_text()[:40]}' is cut by the figure edge")
    return sorted(set(problems))


def _run(tmp_path, name, data, command):
    from click.testing import CliRunner

    from thinwall_cli.cli import main

    case = tmp_path / f"{name}.yaml"
    data["name"] = name
    case.write_text(yaml.safe_dump(data))
    run = CliRunner().invoke(main, [command, str(case), "--out", str(tmp_path), "--no-plots"])
    assert run.exit_code == 0, run.output
    return tmp_path / f"{name}.h5"


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("figures")
    out = {}
    data = yaml.safe_load((CONFIGS / "paper" / "table_3_2.yaml").read_text())
    out["modes"] = _run(tmp, "modes", data, "modes")
    data = yaml.safe_load((CONFIGS / "examples" / "smoke.yaml").read_text())
    data["lobes"].update(methods=["exact", "sdm"], crossings="first", speed={"start": 1300, "stop": 1500, "count": 3})
    out["lobes"] = _run(tmp, "lobes", data, "lobes")
    data = yaml.safe_load((CONFIGS / "paper" / "fig_5_6.yaml").read_text())
    data["sdof"]["steps"] = [18]
    data["lobes"]["speed"]["count"] = 12
    out["sdof"] = _run(tmp, "sdof", data, "lobes")
    data = yaml.safe_load((CONFIGS / "paper" / "fig_4_2.yaml").read_text())
    data.pop("lobes")
    data.pop("design")
    data["pbh"]["speed"]["count"] = 4
    data["pbh"]["kappa"]["count"] = 5
    out["pbh"] = _run(tmp, "pbh", data, "pbh")
    out["tune"] = _run(tmp, "tune", yaml.safe_load((CONFIGS / "paper" / "fig_7_3.yaml").read_text()), "tune")
    data = yaml.safe_load((CONFIGS / "paper" / "fig_4_3.yaml").read_text())
    data.pop("lobes")
    data["design"].update(speeds=[2000], check_substeps=2, kappa={"max": 3e5, "rtol": 1e-3})
    data["design"].pop("settling", None)
    out["design"] = _run(tmp, "design", data, "design")
    return out


@pytest.mark.parametrize("family", ["modes", "lobes", "sdof", "pbh", "tune", "design"])
def test_no_legend_covers_data_or_labels_and_no_text_is_cut(results, family):
    figs = figures_for(read_result(results[family]))
    assert figs
    problems = {name: layout_problems(fig) for name, fig in figs.items()}
    assert not any(problems.values()), {k: v for k, v in problems.items() if v}


def test_fig_4_5_shows_the_published_and_the_resolved_design_on_the_plant_and_clips_one_that_grows():
    """Fig 4.5's bottom panel: the settling design as published (k = 18 design model) and
    the resolved one, side by side on the plant; a response that grows (unstable on the
    plant) is clipped to the scale of the others and its label says so."""
    from thinwall_cli.plots.lobes import plot_settling

    t = np.arange(41) * 1.0
    decay = 1e-4 * np.exp(-t / 5)[:, None] * np.ones((1, 18))
    attrs = {"speed_rpm": 900.0, "kappa": 7e4, "static_force_N": 49.0, "weight_W1": 1.0, "weight_W2": 1.0,
             "weight_W3": 1.0, "weight_R": 1.0, "weight_R_d": 1.0, "weight_q_i": 1.0, "slowest_time_constant_s": 5.0,
             "settling_time_s": 20.0, "settling_time_lqg_integral_s": 20.0, "settling_time_converged_s": 20.0,
             "settling_time_plant_s": np.inf, "plant_substeps": 16}
    g = {"time_s": t, "sensor_m": decay, "sensor_lqg_integral_m": decay, "sensor_plant_m": 1e-4 * np.exp(t / 2)[:, None]
         * np.ones((1, 18)), "resolved": {"sensor_plant_m": decay, "@attrs": {"design_substeps": 8,
                                                                                "settling_time_plant_s": 20.0}},
         "@attrs": attrs}
    fig = plot_settling({"settling": {"900": g}}, "900")
    bottom = fig.axes[-1]
    labels = [line.get_label() for line in bottom.get_lines()]
    assert any(s.startswith("as published (k = 18 design model): does not settle (grows to") and "unstable there" in s
               for s in labels)
    assert "resolved design (design model 8 steps per pass): settles in 20 s" in labels
    assert bottom.get_ylim()[1] == pytest.approx(1.5 * 0.1)  # mm: the design model's peak, not the growth's
