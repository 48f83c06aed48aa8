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
    # a fold (1939 rpm), an interior lobe peak (1920 rpm) and the traced minimum (1946 rpm)
    data["lobes"].update(methods=["exact", "sdm"], crossings="first", speed={"start": 1890, "stop": 1980, "count": 4})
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


def _legend_texts(fig) -> list[str]:
    """Every legend entry of a figure, its wrapped lines joined again."""
    legends = [*fig.legends, *(ax.get_legend() for ax in fig.axes if ax.get_legend())]
    return [" ".join(line.strip() for line in t.get_text().split("\n")) for leg in legends for t in leg.get_texts()]


def _table(rpm, kappa, **attrs) -> dict:
    """A grid-only exact lobe table (every speed computed and certified), for figures of shapes
    no small run gives."""
    n = len(rpm)
    return {"speed_rpm": np.asarray(rpm, dtype=float), "kappa_crit": np.asarray(kappa, dtype=float),
            "status": np.zeros(n, dtype=int), "certified": np.ones(n, dtype=bool),
            "chatter_frequency_hz": np.full(n, 2300.0),
            "@attrs": {"method": "exact", "kappa_max": 4e6, "specific_force": 850e6, **attrs}}


def canvas_coverage(fig) -> float:
    """The share of the canvas inside the axes with their ticks, labels and titles (legends
    not counted): the area of the union of their boxes."""
    r = FigureCanvasAgg(fig).get_renderer()
    fig.draw(r)
    w, h = int(fig.bbox.width), int(fig.bbox.height)
    covered = np.zeros((h, w), dtype=bool)
    for ax in fig.axes:
        for a in (ax, *ax.child_axes):
            b = a.get_tightbbox(r, bbox_extra_artists=[])
            covered[max(int(b.y0), 0):min(int(b.y1), h), max(int(b.x0), 0):min(int(b.x1), w)] = True
    return float(covered.mean())


def _contrast_to_white(rgb) -> float:
    """The WCAG contrast ratio of a colour (r, g, b in 0..1) to white."""
    c = np.asarray(rgb, dtype=float)
    lin = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    return 1.05 / (float(lin @ [0.2126, 0.7152, 0.0722]) + 0.05)


def test_the_lobe_figure_marks_the_best_speeds_the_summary_names_and_each_absolute_limit_in_n_per_m_and_mm(results):
    """★ at every interior lobe peak `lobe_highlights` returns (the summary's best speeds),
    never at a range end; one legend entry per curve with its absolute limit in N/m and as
    b_lim in mm (the traced minimum where traced) and its best speeds."""
    from thinwall_cli.plots.lobes import known, plot_tube_lobes, style_of
    from thinwall_cli.results.queries import lobe_highlights, reported_limit

    result = read_result(results["lobes"])
    fig = plot_tube_lobes(result)
    ax = fig.axes[0]
    stars = np.concatenate([line.get_xdata() for line in ax.get_lines() if line.get_marker() == "*"])
    texts = _legend_texts(fig)
    expected = set()
    for v, t in result["lobes"].items():
        _, peaks = lobe_highlights(np.where(known(t), t["kappa_crit"], np.nan))
        assert peaks, v
        expected |= {float(t["speed_rpm"][j]) for j in peaks}
        at, kappa = reported_limit(t)
        mm = 1e3 * kappa / t["@attrs"]["specific_force"]
        entry = [s for s in texts if s.startswith(style_of(result["lobes"], v)["label"] + ", traced:"
                                                  if "branches" in t else style_of(result["lobes"], v)["label"] + ":")]
        assert len(entry) == 1, (v, texts)
        assert f"absolute limit {kappa:.4g} N/m = b_lim {mm:.3g} mm at {at:.1f} rpm" in entry[0], entry
        assert "best speed " + ", ".join(f"{t['speed_rpm'][j]:.0f}" for j in peaks) + " rpm" in entry[0], entry
    assert set(stars.tolist()) == expected
    rpm = result["lobes"]["no_arm"]["speed_rpm"]
    assert rpm[0] not in expected and rpm[-1] not in expected


def test_a_peak_at_the_range_end_is_no_best_speed_but_an_arrow_and_a_limit_at_the_end_is_flagged():
    """A curve still rising at the end of the range above every interior peak: the end is
    marked with an open arrow and "extend lobes.speed.stop", not as a best speed; an absolute
    limit at the first grid speed says it may be lower beyond the range."""
    from thinwall_cli.plots.lobes import plot_tube_lobes

    rpm = np.linspace(500, 1500, 11)
    kappa = np.array([6.6, 7.0, 8.0, 7.5, 7.2, 7.8, 9.0, 8.5, 9.5, 11.0, 14.0]) * 1e5
    fig = plot_tube_lobes({"lobes": {"no_arm": _table(rpm, kappa)}})
    ax = fig.axes[0]
    stars = np.concatenate([line.get_xdata() for line in ax.get_lines() if line.get_marker() == "*"])
    assert sorted(stars) == [700.0, 1100.0]
    arrows = [line for line in ax.get_lines() if line.get_marker() == ">"]
    assert len(arrows) == 1 and list(arrows[0].get_xdata()) == [1500.0]
    (entry,) = [s for s in _legend_texts(fig) if s.startswith("no arm (exact):")]
    assert "still rising at 1500 rpm: extend lobes.speed.stop" in entry
    assert "absolute limit 6.6e+05 N/m = b_lim 0.776 mm at 500.0 rpm (at the range start: may be lower beyond)" in entry


def test_a_limit_traced_inside_the_range_is_not_flagged_as_at_its_end():
    """The smoke grid's lowest κ_crit is its last speed, but the traced limit lies at 1026 rpm:
    not at the range end; one traced at the grid speed itself (to rounding) is."""
    from thinwall_cli.results.queries import limit_at_range_end

    kappa, rpm = [4.0e4, 6.4e4, 2.1e4], [800.0, 1200.0, 1600.0]
    assert limit_at_range_end(kappa) == 2
    assert limit_at_range_end(kappa, rpm, 1026.3) is None
    assert limit_at_range_end(kappa, rpm, 1599.9999999999998) == 2


def test_the_b_lim_and_kappa_axes_label_three_ticks_or_more_on_a_narrow_range():
    """The ringed tube's κ_crit spans 6.6e5-1.4e6 N/m (b_lim 0.78-1.6 mm at 850 N/mm²): less
    than one decade, where 1-2-5 ticks would label one value."""
    from thinwall_cli.plots.lobes import plot_tube_lobes

    rpm = np.linspace(500, 6000, 12)
    fig = plot_tube_lobes({"lobes": {"no_arm": _table(rpm, np.linspace(6.6e5, 1.4e6, 12) * (1 + 0.1 * np.sin(rpm)))}})
    FigureCanvasAgg(fig).draw()
    ax = fig.axes[0]
    (b_lim,) = ax.child_axes
    assert "b_lim (mm)" in b_lim.get_ylabel()
    for axis in (b_lim.yaxis, ax.yaxis):
        labels = [t.get_text() for t in _drawn_ticklabels(axis) if t.get_text()]
        assert len(labels) >= 3, labels


def test_the_stable_shading_is_visibly_not_white_and_titles_say_how_to_read_the_figure(results):
    """The stable region's colour on white has a contrast ratio of at least 1.2:1 (the
    former (238, 247, 238) had 1.09:1); the titles say in words what is drawn."""
    from matplotlib.collections import PolyCollection
    from matplotlib.colors import to_rgba

    fig = figures_for(read_result(results["lobes"]))["lobes"]
    ax, freq = fig.axes[:2]
    (shade,) = [c for c in ax.collections if isinstance(c, PolyCollection)]
    r, g, b, a = to_rgba(shade.get_facecolor()[0])
    on_white = 1.0 - a * (1.0 - np.array([r, g, b]))
    assert _contrast_to_white(on_white) >= 1.2
    assert ax.get_title().startswith("Stable cutting below each curve: the highest cutting stiffness κ without chatter")
    assert freq.get_title().startswith("the chatter frequency at the stability limit")


def test_the_zoom_panel_shows_the_traced_curve_around_the_traced_minimum_only(results):
    """The zoom panel's speeds hold the traced absolute limit and lie within the run of traced
    curve around it (no span not traced, no fold, inside)."""
    from thinwall_cli.plots.lobes import traced_curve

    result = read_result(results["lobes"])
    fig = figures_for(result)["lobes"]
    (zoom,) = [ax for ax in fig.axes if ax.get_title().startswith("close-up of the lowest lobe")]
    t = result["lobes"]["no_arm"]
    at = t["@attrs"]["traced_absolute_limit_rpm"]
    r, _, drawn = traced_curve(t)
    lo, hi = zoom.get_xlim()
    assert lo <= at <= hi
    inside = (r > lo) & (r < hi)
    assert drawn[np.flatnonzero(inside)[0] - 1:np.flatnonzero(inside)[-1] + 1].all()  # every span in view traced


def test_folds_are_drawn_and_explained_in_the_legend(results):
    """The lobe figure draws each fold as a dotted drop from the traced branch to the fold,
    with a legend entry saying what it is."""
    result = read_result(results["lobes"])
    fig = figures_for(result)["lobes"]
    folds = result["lobes"]["no_arm"]["folds"]
    assert len(folds["kappa"]) >= 1
    drops = [line for line in fig.axes[0].get_lines() if line.get_linestyle() == ":" and line.get_label().startswith("fold")]
    assert drops and np.isclose(np.nanmin(drops[0].get_xdata()), folds["speed_rpm"][0])
    assert any(s.startswith("fold (dotted drop): an unstable island opens below the curve") for s in _legend_texts(fig))


def test_the_natural_frequency_lines_of_the_tool_frf_are_named_in_the_legend(results):
    modes = read_result(results["modes"])
    frf = figures_for(modes)["tool_frf"]
    kept = int(modes["checks"]["frf"]["@attrs"]["modes"])
    grey = [line for line in frf.axes[0].get_lines() if line.get_color() == "0.7"]
    assert len(grey) == kept
    assert f"natural frequencies of the part's {kept} kept modes" in _legend_texts(frf)


@pytest.mark.parametrize("family, name", [("lobes", "lobes"), ("modes", "tool_frf")])
def test_the_axes_cover_three_quarters_of_the_canvas(results, family, name):
    """No wasted canvas: the axes (with their labels) cover at least 75 % of the figure; the
    legends sit in the rest (the lobe figure's right-hand legends left 45 % empty)."""
    fig = figures_for(read_result(results[family]))[name]
    assert canvas_coverage(fig) >= 0.75
