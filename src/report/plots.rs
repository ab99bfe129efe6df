//! The report's plots, drawn with plotters into SVG strings: wind-tunnel data with fits and
//! residuals, the s-plane, mode-shape phasors, time histories of model against log, and the
//! closed-loop mission track.
//! Sizes and fonts are chosen for print: a 960 x 680 px figure becomes a 960 x 680 pt page,
//! about 13 pt axis labels when the page is printed on A4.

use super::{Figure, ReportError};
use plotters::chart::MeshStyle;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::Shift;
use plotters::prelude::*;

/// Figure width (px).
pub const W: u32 = 960;
/// Figure height (px).
pub const H: u32 = 680;
const FONT: &str = "sans-serif";
const TITLE_PX: u32 = 24;
const LABEL_PX: u32 = 17;
const TICK_PX: u32 = 15;

/// Series colours, distinguishable in print and for most colour-blind readers (Okabe-Ito).
pub const COLORS: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(120, 120, 120),
];

/// Text sizes (px) and grid colour of a chart's axes and legend, one per kind of panel.
#[derive(Debug, Clone, Copy)]
struct Look {
    /// Tick labels.
    tick: u32,
    /// Axis descriptions.
    desc: u32,
    /// The light grid lines.
    grid: RGBColor,
    /// Legend entries.
    legend: u32,
}

/// Light grey of the grid of the stacked, mode-shape and mission panels.
const GRID: RGBColor = RGBColor(238, 238, 238);

/// A figure's one or two large panels (wind-tunnel fits and residuals, the s-plane).
const PANEL: Look = Look {
    tick: TICK_PX,
    desc: LABEL_PX,
    grid: RGBColor(235, 235, 235),
    legend: TICK_PX,
};
/// Panels stacked on a page (time histories, Bode magnitude, phase and coherence).
const STACKED: Look = Look {
    tick: 13,
    desc: 15,
    grid: GRID,
    legend: 13,
};
/// The small panels of a grid of mode shapes.
const PHASORS: Look = Look {
    tick: 13,
    desc: 14,
    grid: GRID,
    legend: 13,
};
/// The mission track's plan and altitude panels.
const MISSION: Look = Look {
    tick: TICK_PX,
    desc: LABEL_PX,
    grid: GRID,
    legend: 13,
};

impl Look {
    /// `m` with this look's tick and axis-description fonts and grid colour.
    fn mesh<'m, 'a, 'b, X, Y, XT, YT, DB>(
        &self,
        m: &'m mut MeshStyle<'a, 'b, X, Y, DB>,
    ) -> &'m mut MeshStyle<'a, 'b, X, Y, DB>
    where
        X: Ranged<ValueType = XT> + ValueFormatter<XT>,
        Y: Ranged<ValueType = YT> + ValueFormatter<YT>,
        DB: DrawingBackend,
    {
        m.label_style((FONT, self.tick))
            .axis_desc_style((FONT, self.desc))
            .light_line_style(self.grid)
    }

    /// Draws `chart`'s legend at `at`: a framed, nearly opaque white box.
    fn legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
        &self,
        chart: &mut ChartContext<'a, DB, CT>,
        at: SeriesLabelPosition,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        chart
            .configure_series_labels()
            .position(at)
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .label_font((FONT, self.legend))
            .draw()
    }
}

type DrawResult = Result<(), Box<dyn std::error::Error>>;

fn draw_err(e: Box<dyn std::error::Error>) -> ReportError {
    ReportError::Draw(e.to_string())
}

/// A figure from a drawing closure on a W x H white SVG with `title` on top.
pub fn figure(
    name: &str,
    title: &str,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<SVGBackend, Shift>) -> DrawResult,
) -> Result<Figure, ReportError> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        let res: DrawResult = (|| {
            root.fill(&WHITE)?;
            let body = root.titled(title, (FONT, TITLE_PX))?;
            draw(&body)?;
            root.present()?;
            Ok(())
        })();
        res.map_err(draw_err)?;
    }
    Ok(Figure {
        name: name.to_string(),
        title: title.to_string(),
        svg,
    })
}

/// (min, max) of finite values, widened by `pad` of the span (and never empty).
pub fn range(values: impl IntoIterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (lo, hi) = values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    let span = if span > 1e-12 * (1.0 + hi.abs()) {
        span
    } else {
        (0.1 * hi.abs()).max(1e-3)
    };
    (lo - pad * span, hi + pad * span)
}

/// Measured points and fitted curves of one coefficient, grouped by a setting.
#[derive(Debug, Clone)]
pub struct FitGroup {
    /// Legend text ("δe = 10 deg").
    pub label: String,
    /// (alpha deg, measured value).
    pub points: Vec<(f64, f64)>,
    /// (alpha deg, fitted value): a smooth curve.
    pub curve: Vec<(f64, f64)>,
    /// (alpha deg, measured - fitted).
    pub residuals: Vec<(f64, f64)>,
}

/// A wind-tunnel figure: data and fit on top, residuals below (Figures 5-7 to 5-10, with the
/// residual panel added). `rms` draws the +-2 RMS band of the residuals.
pub fn fit_figure(
    name: &str,
    title: &str,
    y_desc: &str,
    subtitle: &str,
    groups: &[FitGroup],
    rms: f64,
) -> Result<Figure, ReportError> {
    figure(name, title, (W, H), |area| {
        let sub_h = 26;
        let (sub, rest) = area.split_vertically(sub_h);
        sub.draw(&Text::new(
            subtitle.to_string(),
            (70, 4),
            (FONT, TICK_PX).into_font().color(&RGBColor(50, 50, 50)),
        ))?;
        let (top, bottom) = rest.split_vertically((H as f64 * 0.58) as u32);
        let (x0, x1) = range(
            groups
                .iter()
                .flat_map(|g| g.points.iter().chain(&g.curve).map(|p| p.0)),
            0.03,
        );
        let (y0, y1) = range(
            groups
                .iter()
                .flat_map(|g| g.points.iter().chain(&g.curve).map(|p| p.1)),
            0.08,
        );
        let mut chart = ChartBuilder::on(&top)
            .margin_left(12)
            .margin_right(24)
            .margin_top(6)
            .x_label_area_size(44)
            .y_label_area_size(78)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        PANEL
            .mesh(&mut chart.configure_mesh())
            .x_desc("angle of attack α (deg)")
            .y_desc(y_desc)
            .draw()?;
        for (i, g) in groups.iter().enumerate() {
            let c = COLORS[i % COLORS.len()];
            chart
                .draw_series(LineSeries::new(g.curve.iter().copied(), c.stroke_width(2)))?
                .label(format!("fit, {}", g.label))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 22, y)], c.stroke_width(2))
                });
            chart
                .draw_series(
                    g.points
                        .iter()
                        .map(|&p| Circle::new(p, 4, c.stroke_width(1))),
                )?
                .label(format!("tunnel, {}", g.label))
                .legend(move |(x, y)| Circle::new((x + 11, y), 4, c.stroke_width(1)));
        }
        PANEL.legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
        let rmax = groups
            .iter()
            .flat_map(|g| g.residuals.iter().map(|p| p.1.abs()))
            .fold(2.5 * rms, f64::max)
            * 1.15;
        let rmax = if rmax > 0.0 { rmax } else { 1e-3 };
        let mut res = ChartBuilder::on(&bottom)
            .margin_left(12)
            .margin_right(24)
            .margin_top(10)
            .margin_bottom(4)
            .x_label_area_size(44)
            .y_label_area_size(78)
            .build_cartesian_2d(x0..x1, -rmax..rmax)?;
        PANEL
            .mesh(&mut res.configure_mesh())
            .x_desc("angle of attack α (deg)")
            .y_desc("residual (measured − fit)")
            .y_labels(7)
            .draw()?;
        res.draw_series(LineSeries::new(
            [(x0, 0.0), (x1, 0.0)],
            BLACK.stroke_width(1),
        ))?;
        let band = RGBColor(120, 120, 120);
        res.draw_series(LineSeries::new(
            [(x0, -2.0 * rms), (x1, -2.0 * rms)],
            band.stroke_width(1),
        ))?;
        res.draw_series(LineSeries::new(
            [(x0, 2.0 * rms), (x1, 2.0 * rms)],
            band.stroke_width(1),
        ))?
        .label("± 2 RMS of the fit")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], band));
        for (i, g) in groups.iter().enumerate() {
            let c = COLORS[i % COLORS.len()];
            res.draw_series(g.residuals.iter().map(|&p| Circle::new(p, 3, c.filled())))?;
        }
        PANEL.legend(&mut res, SeriesLabelPosition::UpperRight)?;
        Ok(())
    })
}

/// One eigenvalue for the s-plane.
#[derive(Debug, Clone)]
pub struct Pole {
    /// Name of the mode the eigenvalue belongs to (the legend entry).
    pub mode: String,
    /// Real part (1/s).
    pub re: f64,
    /// Imaginary part (rad/s); the conjugate is drawn too when it is not 0.
    pub im: f64,
}

/// The s-plane: each mode's eigenvalues (conjugates too), a legend by mode, the imaginary axis.
pub fn s_plane(name: &str, title: &str, poles: &[Pole]) -> Result<Figure, ReportError> {
    figure(name, title, (W, H), |area| {
        let (x0, x1) = range(poles.iter().map(|p| p.re).chain([0.0]), 0.08);
        let ym = poles
            .iter()
            .map(|p| p.im.abs())
            .fold(0.0, f64::max)
            .max(1.0)
            * 1.15;
        let mut chart = ChartBuilder::on(area)
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(78)
            .build_cartesian_2d(x0..x1, -ym..ym)?;
        PANEL
            .mesh(&mut chart.configure_mesh())
            .x_desc("real part Re(λ) (1/s)")
            .y_desc("imaginary part Im(λ) (rad/s)")
            .draw()?;
        chart.draw_series(LineSeries::new(
            [(0.0, -ym), (0.0, ym)],
            BLACK.stroke_width(1),
        ))?;
        chart.draw_series(LineSeries::new(
            [(x0, 0.0), (x1, 0.0)],
            BLACK.stroke_width(1),
        ))?;
        let mut names: Vec<&str> = Vec::new();
        for p in poles {
            if !names.contains(&p.mode.as_str()) {
                names.push(&p.mode);
            }
        }
        for (i, n) in names.iter().enumerate() {
            let c = COLORS[i % COLORS.len()];
            let pts: Vec<(f64, f64)> = poles
                .iter()
                .filter(|p| p.mode == *n)
                .flat_map(|p| {
                    if p.im != 0.0 {
                        vec![(p.re, p.im), (p.re, -p.im)]
                    } else {
                        vec![(p.re, 0.0)]
                    }
                })
                .collect();
            chart
                .draw_series(pts.iter().map(|&p| Cross::new(p, 7, c.stroke_width(3))))?
                .label(n.to_string())
                .legend(move |(x, y)| Cross::new((x + 10, y), 6, c.stroke_width(3)));
        }
        PANEL.legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
        Ok(())
    })
}

/// One mode shape: (state, magnitude, phase in degrees), scaled to the largest = 1.
#[derive(Debug, Clone)]
pub struct Phasors {
    /// Name of the mode (the panel title).
    pub mode: String,
    /// Eigenvalue text for the panel caption.
    pub caption: String,
    /// (state name, relative magnitude 0..1, phase in degrees) of each state.
    pub components: Vec<(String, f64, f64)>,
}

/// Mode-shape phasor diagrams, one panel per mode: an arrow per state from the origin at its
/// relative magnitude and phase (the reference state at 0 deg).
pub fn phasors(name: &str, title: &str, modes: &[Phasors]) -> Result<Figure, ReportError> {
    let n = modes.len().max(1);
    let cols = n.min(3);
    let rows = n.div_ceil(cols);
    // Square plot areas: a panel's width plus its caption and axis labels for its height.
    let size = (W, (rows as u32) * (W / cols as u32 + 40) + 40);
    figure(name, title, size, |area| {
        let panels = area.split_evenly((rows, cols));
        for (m, panel) in modes.iter().zip(panels.iter()) {
            let big = m
                .components
                .iter()
                .map(|c| c.1)
                .fold(0.0, f64::max)
                .max(1e-300);
            // Equal scales on both axes, so that a phase reads as an angle.
            let (pw, ph) = panel.dim_in_pixel();
            let plot_w = pw as f64 - 28.0 - 46.0;
            let plot_h = ph as f64 - 28.0 - 34.0 - LABEL_PX as f64 - 10.0;
            let (xr, yr) = if plot_w > plot_h {
                (1.3 * plot_w / plot_h, 1.3)
            } else {
                (1.3, 1.3 * plot_h / plot_w)
            };
            let mut chart = ChartBuilder::on(panel)
                .caption(format!("{} ({})", m.mode, m.caption), (FONT, LABEL_PX))
                .margin(14)
                .x_label_area_size(34)
                .y_label_area_size(46)
                .build_cartesian_2d(-xr..xr, -yr..yr)?;
            PHASORS
                .mesh(&mut chart.configure_mesh())
                .x_desc("real (relative)")
                .y_desc("imaginary (relative)")
                .x_labels(5)
                .y_labels(5)
                .draw()?;
            let circle: Vec<(f64, f64)> = (0..=72)
                .map(|k| {
                    let t = k as f64 * 5f64.to_radians();
                    (t.cos(), t.sin())
                })
                .collect();
            chart.draw_series(LineSeries::new(circle, RGBColor(190, 190, 190)))?;
            for (i, (state, mag, phase)) in m.components.iter().enumerate() {
                let r = mag / big;
                if r < 0.01 {
                    continue;
                }
                let c = COLORS[i % COLORS.len()];
                let (x, y) = (r * phase.to_radians().cos(), r * phase.to_radians().sin());
                chart.draw_series(LineSeries::new([(0.0, 0.0), (x, y)], c.stroke_width(3)))?;
                chart.draw_series([Circle::new((x, y), 4, c.filled())])?;
                if r < 0.08 {
                    // Too short to label without covering the others; the table gives it.
                    continue;
                }
                let (lx, ly) = (x + 0.08 * x.signum(), y + 0.08 * y.signum());
                chart.draw_series([Text::new(
                    format!("{state} {r:.2}, {phase:.0}°"),
                    (
                        lx.clamp(-xr + 0.05, xr - 0.65),
                        ly.clamp(-yr + 0.1, yr - 0.05),
                    ),
                    (FONT, 13).into_font().color(&c),
                )])?;
            }
        }
        Ok(())
    })
}

/// One panel of a time-history figure.
#[derive(Debug, Clone)]
pub struct Trace {
    /// Axis text with unit: "α (deg)".
    pub y_desc: String,
    /// Named series: (label, points (t, value)).
    pub series: Vec<(String, Vec<(f64, f64)>)>,
}

/// Time histories, one panel per trace in a grid of two columns; series share colours across
/// panels (the first series black, e.g. the log), legend in the first panel.
pub fn time_histories(name: &str, title: &str, traces: &[Trace]) -> Result<Figure, ReportError> {
    let rows = traces.len().div_ceil(2).max(1);
    let size = (W, (rows as u32 * 200 + 60).max(H));
    figure(name, title, size, |area| {
        let panels = area.split_evenly((rows, 2));
        for (k, (tr, panel)) in traces.iter().zip(panels.iter()).enumerate() {
            let (t0, t1) = range(tr.series.iter().flat_map(|s| s.1.iter().map(|p| p.0)), 0.0);
            let (y0, y1) = range(tr.series.iter().flat_map(|s| s.1.iter().map(|p| p.1)), 0.06);
            let mut chart = ChartBuilder::on(panel)
                .margin(8)
                .margin_right(16)
                .x_label_area_size(38)
                .y_label_area_size(70)
                .build_cartesian_2d(t0..t1, y0..y1)?;
            STACKED
                .mesh(&mut chart.configure_mesh())
                .x_desc("time t (s)")
                .y_desc(tr.y_desc.as_str())
                .x_labels(6)
                .y_labels(5)
                .draw()?;
            for (i, (label, pts)) in tr.series.iter().enumerate() {
                let c = if i == 0 {
                    BLACK
                } else {
                    COLORS[(i - 1) % COLORS.len()]
                };
                let w = if i == 0 { 2 } else { 1 };
                chart
                    .draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(w)))?
                    .label(label.as_str())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 22, y)], c.stroke_width(2))
                    });
            }
            if k == 0 {
                STACKED.legend(&mut chart, SeriesLabelPosition::UpperRight)?;
            }
        }
        Ok(())
    })
}

/// Thins a series to at most `n` points by taking every k-th (figures stay small; the
/// shapes plotted here are smooth at the log's 100 Hz).
pub fn thin(points: Vec<(f64, f64)>, n: usize) -> Vec<(f64, f64)> {
    if points.len() <= n || n < 2 {
        return points;
    }
    let k = points.len().div_ceil(n);
    let last = *points.last().expect("non-empty");
    let mut v: Vec<(f64, f64)> = points.into_iter().step_by(k).collect();
    if v.last() != Some(&last) {
        v.push(last);
    }
    v
}

/// A waypoint as the track figure draws it.
#[derive(Debug, Clone, Copy)]
pub struct WaypointMark {
    /// North position of the centre (m).
    pub north: f64,
    /// East position of the centre (m).
    pub east: f64,
    /// Target altitude (m).
    pub altitude: f64,
    /// Capture radius (m), drawn as a circle.
    pub radius: f64,
}

/// The closed-loop mission track (Figure 1-8's analogue): north against east with the
/// waypoints and their capture circles on the left (equal scales), altitude against time with
/// the target altitude on the right. `track` is (t, north, east, h, target altitude).
pub fn mission_track(
    name: &str,
    title: &str,
    subtitle: &str,
    waypoints: &[WaypointMark],
    start: (f64, f64),
    track: &[(f64, f64, f64, f64, f64)],
) -> Result<Figure, ReportError> {
    figure(name, title, (W, H), |area| {
        let (sub, rest) = area.split_vertically(26);
        sub.draw(&Text::new(
            subtitle.to_string(),
            (70, 4),
            (FONT, TICK_PX).into_font().color(&RGBColor(50, 50, 50)),
        ))?;
        let (left, right) = rest.split_horizontally(W / 2);
        mission_plan(&left, waypoints, start, track)?;
        mission_altitude(&right, track)
    })
}

/// Left half of [`mission_track`]: north against east at equal scales with the waypoints,
/// their capture circles, the start and the flown track.
fn mission_plan(
    left: &DrawingArea<SVGBackend, Shift>,
    waypoints: &[WaypointMark],
    start: (f64, f64),
    track: &[(f64, f64, f64, f64, f64)],
) -> DrawResult {
    // Equal scales: one square span for east and north, over the track, the capture circles
    // and the start.
    let extent = |along: fn(&(f64, f64, f64, f64, f64)) -> f64,
                  centre: fn(&WaypointMark) -> f64,
                  at_start: f64| {
        let circles = waypoints
            .iter()
            .flat_map(|w| [centre(w) - w.radius, centre(w) + w.radius]);
        range(
            track.iter().map(along).chain(circles).chain([at_start]),
            0.05,
        )
    };
    let (e0, e1) = extent(|p| p.2, |w| w.east, start.1);
    let (n0, n1) = extent(|p| p.1, |w| w.north, start.0);
    let half = 0.5 * (e1 - e0).max(n1 - n0);
    let (ec, nc) = (0.5 * (e0 + e1), 0.5 * (n0 + n1));
    let mut chart = ChartBuilder::on(left)
        .margin(10)
        .x_label_area_size(44)
        .y_label_area_size(70)
        .build_cartesian_2d(ec - half..ec + half, nc - half..nc + half)?;
    MISSION
        .mesh(&mut chart.configure_mesh())
        .x_desc("east (m)")
        .y_desc("north (m)")
        .draw()?;
    chart
        .draw_series(LineSeries::new(
            track.iter().map(|p| (p.2, p.1)),
            COLORS[0].stroke_width(2),
        ))?
        .label("flown track")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], COLORS[0].stroke_width(2)));
    let circle = |w: &WaypointMark| {
        (0..=72)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / 72.0;
                (w.east + w.radius * a.sin(), w.north + w.radius * a.cos())
            })
            .collect::<Vec<_>>()
    };
    let c = COLORS[1];
    for (i, w) in waypoints.iter().enumerate() {
        let s = chart.draw_series(LineSeries::new(circle(w), c.stroke_width(1)))?;
        if i == 0 {
            s.label("capture radius")
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], c));
        }
    }
    chart
        .draw_series(
            waypoints
                .iter()
                .map(|w| Cross::new((w.east, w.north), 7, c.stroke_width(2))),
        )?
        .label("waypoint")
        .legend(move |(x, y)| Cross::new((x + 11, y), 6, c.stroke_width(2)));
    chart.draw_series(waypoints.iter().enumerate().map(|(i, w)| {
        Text::new(
            format!("{}", i + 1),
            (w.east + 0.04 * half, w.north + 0.04 * half),
            (FONT, LABEL_PX),
        )
    }))?;
    chart
        .draw_series([TriangleMarker::new(
            (start.1, start.0),
            8,
            COLORS[2].filled(),
        )])?
        .label("start")
        .legend(|(x, y)| TriangleMarker::new((x + 11, y), 6, COLORS[2].filled()));
    MISSION.legend(&mut chart, SeriesLabelPosition::LowerRight)?;
    Ok(())
}

/// Right half of [`mission_track`]: the flown and the target altitude against time.
fn mission_altitude(
    right: &DrawingArea<SVGBackend, Shift>,
    track: &[(f64, f64, f64, f64, f64)],
) -> DrawResult {
    let (t0, t1) = range(track.iter().map(|p| p.0), 0.0);
    let (h0, h1) = range(track.iter().flat_map(|p| [p.3, p.4]), 0.1);
    let mut ch = ChartBuilder::on(right)
        .margin(10)
        .x_label_area_size(44)
        .y_label_area_size(70)
        .build_cartesian_2d(t0..t1, h0..h1)?;
    MISSION
        .mesh(&mut ch.configure_mesh())
        .x_desc("time t (s)")
        .y_desc("altitude h (m)")
        .draw()?;
    ch.draw_series(LineSeries::new(
        track.iter().map(|p| (p.0, p.4)),
        COLORS[1].stroke_width(1),
    ))?
    .label("target (waypoint altitude)")
    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], COLORS[1].stroke_width(1)));
    ch.draw_series(LineSeries::new(
        track.iter().map(|p| (p.0, p.3)),
        COLORS[0].stroke_width(2),
    ))?
    .label("flown altitude")
    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], COLORS[0].stroke_width(2)));
    MISSION.legend(&mut ch, SeriesLabelPosition::LowerRight)?;
    Ok(())
}

/// One frequency-response curve of a Bode plot: label and points (f Hz, magnitude dB, phase
/// deg, coherence; NaN coherence for a model, which has none).
pub type BodeCurve<'a> = (&'a str, Vec<BodePoint>);

/// (f Hz, magnitude dB, phase deg, coherence) of a Bode plot.
pub type BodePoint = (f64, f64, f64, f64);

/// Which value of a [`BodePoint`] a panel shows.
type Pick = fn(&BodePoint) -> f64;

/// A Bode plot with coherence: magnitude (dB), phase (deg) and coherence against frequency
/// (Hz, log axis); the first curve drawn as points (measured), the others as lines.
pub fn bode(name: &str, title: &str, curves: &[BodeCurve]) -> Result<Figure, ReportError> {
    let all = || curves.iter().flat_map(|c| c.1.iter());
    let (f0, f1) = range(all().map(|p| p.0), 0.0);
    let panels: [(&str, Pick); 3] = [
        ("magnitude (dB)", |p| p.1),
        ("phase (deg)", |p| p.2),
        ("coherence", |p| p.3),
    ];
    figure(name, title, (W, H + 120), |area| {
        let rows = area.split_evenly((3, 1));
        for (k, ((desc, get), panel)) in panels.iter().zip(rows.iter()).enumerate() {
            let (y0, y1) = if k == 2 {
                (0.0, 1.05)
            } else {
                range(all().map(get), 0.08)
            };
            let mut chart = ChartBuilder::on(panel)
                .margin(8)
                .margin_right(16)
                .x_label_area_size(if k == 2 { 38 } else { 24 })
                .y_label_area_size(70)
                .build_cartesian_2d((f0..f1).log_scale(), y0..y1)?;
            STACKED
                .mesh(&mut chart.configure_mesh())
                .x_desc(if k == 2 { "frequency (Hz)" } else { "" })
                .y_desc(*desc)
                .draw()?;
            for (i, (label, pts)) in curves.iter().enumerate() {
                let c = if i == 0 {
                    BLACK
                } else {
                    COLORS[(i - 1) % COLORS.len()]
                };
                let xy: Vec<(f64, f64)> = pts
                    .iter()
                    .map(|p| (p.0, get(p)))
                    .filter(|p| p.1.is_finite())
                    .collect();
                if i == 0 {
                    chart
                        .draw_series(xy.iter().map(|&p| Circle::new(p, 3, c.filled())))?
                        .label(*label)
                        .legend(move |(x, y)| Circle::new((x + 11, y), 3, c.filled()));
                } else {
                    chart
                        .draw_series(LineSeries::new(xy, c.stroke_width(2)))?
                        .label(*label)
                        .legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 22, y)], c.stroke_width(2))
                        });
                }
            }
            if k == 0 {
                STACKED.legend(&mut chart, SeriesLabelPosition::UpperRight)?;
            }
        }
        Ok(())
    })
}
