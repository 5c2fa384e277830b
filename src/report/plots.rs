//! Figures with plotters, each drawn once for SVG (inlined in the report) and once for PNG.
//! Axes in mm; anchors as ×, stops as +, the ideal path as a grey polyline.

use std::path::Path;

use anyhow::{anyhow, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// How a series is drawn.
#[derive(Clone, Copy, Debug)]
pub enum Style {
    /// A polyline of the given width.
    Line(u32),
    /// Filled dots of the given radius, translucent.
    Dots(u32),
    /// × markers of the given size.
    Crosses(u32),
    /// + markers of the given size.
    Pluses(u32),
    /// Hollow circles of the given radius.
    Rings(u32),
}

/// One series of points.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend entry (empty: none).
    pub name: String,
    /// Colour.
    pub color: RGBColor,
    /// Style.
    pub style: Style,
    /// Points (x, y).
    pub pts: Vec<(f64, f64)>,
}

impl Series {
    /// A new series.
    pub fn new(name: &str, color: RGBColor, style: Style, pts: Vec<(f64, f64)>) -> Self {
        Self {
            name: name.into(),
            color,
            style,
            pts,
        }
    }
}

/// One group of bars: name, colour, and per category the mean and sd (if any).
pub type BarGroup = (String, RGBColor, Vec<Option<(f64, f64)>>);

/// One value of each unit (a trial, a flight) under two settings, a point per unit, over
/// the grey line on which the two are equal: below it, a unit is better under the
/// setting on the y axis. `axes` names the x and y settings; the bounds fit every point.
pub fn paired_scatter(title: String, axes: (String, String), groups: Vec<Series>) -> Plot {
    let all = groups
        .iter()
        .flat_map(|g| g.pts.iter().flat_map(|p| [p.0, p.1]));
    let (lo, hi) = all.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    let (lo, hi) = if lo <= hi { (lo, hi) } else { (0.0, 1.0) };
    let pad = ((hi - lo) * 0.08).max(1.0);
    let (lo, hi) = ((lo - pad).max(0.0), hi + pad);
    let diagonal = Series::new(
        "",
        RGBColor(150, 150, 150),
        Style::Line(1),
        vec![(lo, lo), (hi, hi)],
    );
    Plot::Scatter {
        title,
        series: std::iter::once(diagonal).chain(groups).collect(),
        bounds: (lo, hi, lo, hi),
        axes,
    }
}

/// A legend glyph: two strokes and a circle of radius r with its style.
type Glyph = (Vec<(i32, i32)>, Vec<(i32, i32)>, i32, ShapeStyle);

/// What a figure draws.
#[derive(Clone, Debug)]
pub enum Plot {
    /// A plan view (x–y in mm) with equal scales.
    Plan {
        /// Title.
        title: String,
        /// Series, drawn in order.
        series: Vec<Series>,
        /// (x0, x1, y0, y1) in mm.
        bounds: (f64, f64, f64, f64),
        /// Put the legend in the middle (where a loop leaves room) instead of a corner.
        legend_mid: bool,
    },
    /// Plan views side by side.
    Panels(Vec<Plot>),
    /// Two lengths against each other (mm), such as one value of each trial under two
    /// settings.
    Scatter {
        /// Title.
        title: String,
        /// Series, drawn in order.
        series: Vec<Series>,
        /// (x0, x1, y0, y1) in mm.
        bounds: (f64, f64, f64, f64),
        /// Axis names (x, y).
        axes: (String, String),
    },
    /// Grouped bars with ± sd whiskers.
    Bars {
        /// Title.
        title: String,
        /// Category labels.
        labels: Vec<String>,
        /// (name, colour, per category: mean and sd).
        groups: Vec<BarGroup>,
        /// Y axis label.
        y_desc: String,
    },
    /// Values against time.
    Time {
        /// Title.
        title: String,
        /// Series (x = time s).
        series: Vec<Series>,
        /// Horizontal reference lines (y, label).
        hlines: Vec<(f64, String)>,
        /// Vertical markers (x).
        vlines: Vec<f64>,
        /// Y axis range.
        y_max: f64,
        /// Y axis label.
        y_desc: String,
    },
    /// A heatmap of values (mm) with the value printed in each cell; `None` is left blank.
    Heat {
        /// Title.
        title: String,
        /// Column labels (x).
        x_labels: Vec<String>,
        /// Row labels (y).
        y_labels: Vec<String>,
        /// Axis names (x, y).
        axes: (String, String),
        /// `values[row][col]`.
        values: Vec<Vec<Option<f64>>>,
    },
}

const FONT: &str = "sans-serif";

/// Light yellow (low) to dark red (high).
fn heat_color(f: f64) -> RGBColor {
    let f = f.clamp(0.0, 1.0);
    let lerp = |a: f64, b: f64| (a + (b - a) * f).round() as u8;
    RGBColor(lerp(255.0, 178.0), lerp(247.0, 24.0), lerp(188.0, 43.0))
}

fn err<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow!("drawing failed: {e:?}")
}

/// Makes the PNG backend's text work without system fonts: the font is compiled in.
pub fn init_fonts() -> Result<()> {
    for style in [FontStyle::Normal, FontStyle::Bold] {
        plotters::style::register_font(FONT, style, dejavu::sans::regular())
            .map_err(|_| anyhow!("cannot load the embedded font"))?;
    }
    Ok(())
}

fn draw_series<'a, DB: DrawingBackend + 'a, X, Y>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    s: &Series,
) -> Result<()>
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    let c = s.color;
    let anno = match s.style {
        Style::Line(w) => chart
            .draw_series(LineSeries::new(s.pts.iter().copied(), c.stroke_width(w)))
            .map_err(err)?,
        Style::Dots(r) => chart
            .draw_series(
                s.pts
                    .iter()
                    .map(|&p| Circle::new(p, r, c.mix(0.35).filled())),
            )
            .map_err(err)?,
        Style::Crosses(z) => chart
            .draw_series(
                s.pts
                    .iter()
                    .map(|&p| Cross::new(p, z as i32, c.stroke_width(2))),
            )
            .map_err(err)?,
        Style::Pluses(z) => chart
            .draw_series(s.pts.iter().map(|&p| {
                let z = z as i32;
                EmptyElement::at(p)
                    + PathElement::new(vec![(-z, 0), (z, 0)], c.stroke_width(2))
                    + PathElement::new(vec![(0, -z), (0, z)], c.stroke_width(2))
            }))
            .map_err(err)?,
        Style::Rings(r) => chart
            .draw_series(s.pts.iter().map(|&p| Circle::new(p, r, c.stroke_width(2))))
            .map_err(err)?,
    };
    if !s.name.is_empty() {
        let style = s.style;
        let none = c.mix(0.0);
        let (a, b, r, cs): Glyph = match style {
            Style::Line(_) => (vec![(0, 0), (18, 0)], vec![], 1, none.filled()),
            Style::Dots(_) => (vec![], vec![], 4, c.filled()),
            Style::Rings(_) => (vec![], vec![], 5, c.stroke_width(2)),
            Style::Crosses(_) => (
                vec![(4, -5), (14, 5)],
                vec![(4, 5), (14, -5)],
                1,
                none.filled(),
            ),
            Style::Pluses(_) => (
                vec![(4, 0), (14, 0)],
                vec![(9, -5), (9, 5)],
                1,
                none.filled(),
            ),
        };
        let w = if let Style::Line(w) = style { w + 1 } else { 2 };
        anno.label(s.name.clone()).legend(move |(x, y)| {
            EmptyElement::at((x, y))
                + PathElement::new(a.clone(), c.stroke_width(w))
                + PathElement::new(b.clone(), c.stroke_width(2))
                + Circle::new((9, 0), r, cs)
        });
    }
    Ok(())
}

/// The legend of the named series, at `pos`.
fn draw_legend<'a, DB: DrawingBackend + 'a, X, Y>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    pos: SeriesLabelPosition,
) -> Result<()>
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    chart
        .configure_series_labels()
        .position(pos)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(150, 150, 150))
        .label_font((FONT, 13))
        .draw()
        .map_err(err)?;
    Ok(())
}

/// A plan view, or any two lengths against each other: the series over a mesh with the
/// given bounds (x0, x1, y0, y1) and axis names, and the legend at `legend`.
fn xy_chart<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    series: &[Series],
    (x0, x1, y0, y1): (f64, f64, f64, f64),
    (x_desc, y_desc): (&str, &str),
    legend: SeriesLabelPosition,
) -> Result<()> {
    let mut chart = ChartBuilder::on(root)
        .caption(title, (FONT, 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(58)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .x_labels(9)
        .y_labels(9)
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format!("{v:.0}"))
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 14))
        .light_line_style(RGBColor(246, 246, 246))
        .bold_line_style(RGBColor(222, 222, 222))
        .draw()
        .map_err(err)?;
    for s in series {
        draw_series(&mut chart, s)?;
    }
    draw_legend(&mut chart, legend)
}

fn draw_plot<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, plot: &Plot) -> Result<()> {
    match plot {
        Plot::Panels(views) => {
            let areas = root.split_evenly((1, views.len().max(1)));
            for (a, v) in areas.iter().zip(views) {
                draw_plot(a, v)?;
            }
        }
        Plot::Plan {
            title,
            series,
            bounds,
            legend_mid,
        } => xy_chart(
            root,
            title,
            series,
            *bounds,
            ("x (mm)", "y (mm)"),
            if *legend_mid {
                SeriesLabelPosition::MiddleMiddle
            } else {
                SeriesLabelPosition::UpperRight
            },
        )?,
        Plot::Scatter {
            title,
            series,
            bounds,
            axes,
        } => xy_chart(
            root,
            title,
            series,
            *bounds,
            (&axes.0, &axes.1),
            SeriesLabelPosition::UpperLeft,
        )?,
        Plot::Bars {
            title,
            labels,
            groups,
            y_desc,
        } => {
            let n = labels.len() as f64;
            let top = groups
                .iter()
                .flat_map(|g| g.2.iter().flatten().map(|(m, s)| m + s))
                .fold(10.0f64, f64::max)
                * 1.08;
            let mut chart = ChartBuilder::on(root)
                .caption(title, (FONT, 20))
                .margin(12)
                .x_label_area_size(70)
                .y_label_area_size(58)
                .build_cartesian_2d(0.0..n, 0.0..top)
                .map_err(err)?;
            let labels2 = labels.clone();
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(labels.len() * 2 + 1)
                .x_label_formatter(&move |x| {
                    let i = x.floor() as usize;
                    if (x - i as f64 - 0.5).abs() < 0.01 {
                        labels2.get(i).cloned().unwrap_or_default()
                    } else {
                        String::new()
                    }
                })
                .y_desc(y_desc.as_str())
                .y_label_formatter(&|v| format!("{v:.0}"))
                .label_style((FONT, 12))
                .axis_desc_style((FONT, 14))
                .draw()
                .map_err(err)?;
            let g = groups.len().max(1) as f64;
            let w = 0.8 / g;
            for (gi, (name, color, vals)) in groups.iter().enumerate() {
                let c = *color;
                let rects = vals.iter().enumerate().filter_map(|(i, v)| {
                    v.map(|(m, _)| {
                        let x = i as f64 + 0.1 + gi as f64 * w;
                        Rectangle::new([(x, 0.0), (x + w * 0.92, m)], c.filled())
                    })
                });
                chart
                    .draw_series(rects)
                    .map_err(err)?
                    .label(name.clone())
                    .legend(move |(x, y)| {
                        Rectangle::new([(x, y - 5), (x + 14, y + 5)], c.filled())
                    });
                let bars = vals.iter().enumerate().filter_map(|(i, v)| {
                    v.filter(|(_, sd)| *sd > 0.0).map(|(m, sd)| {
                        let x = i as f64 + 0.1 + gi as f64 * w + w * 0.46;
                        ErrorBar::new_vertical(
                            x,
                            (m - sd).max(0.0),
                            m,
                            m + sd,
                            BLACK.stroke_width(1),
                            6,
                        )
                    })
                });
                chart.draw_series(bars).map_err(err)?;
            }
            draw_legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
        }
        Plot::Heat {
            title,
            x_labels,
            y_labels,
            axes,
            values,
        } => {
            let (nx, ny) = (x_labels.len().max(1), y_labels.len().max(1));
            let flat: Vec<f64> = values.iter().flatten().flatten().copied().collect();
            let lo = flat.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = flat.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let longest = y_labels
                .iter()
                .map(|l| l.chars().count())
                .max()
                .unwrap_or(4) as u32;
            let mut chart = ChartBuilder::on(root)
                .caption(title, (FONT, 18))
                .margin(12)
                .x_label_area_size(50)
                .y_label_area_size((longest * 8 + 40).min(360))
                .build_cartesian_2d(0.0..nx as f64, 0.0..ny as f64)
                .map_err(err)?;
            let (xl, yl) = (x_labels.clone(), y_labels.clone());
            chart
                .configure_mesh()
                .disable_mesh()
                .x_labels(nx * 2 + 1)
                .y_labels(ny * 2 + 1)
                .x_label_formatter(&move |x| {
                    let i = x.floor() as usize;
                    if (x - i as f64 - 0.5).abs() < 0.01 {
                        xl.get(i).cloned().unwrap_or_default()
                    } else {
                        String::new()
                    }
                })
                .y_label_formatter(&move |y| {
                    let i = y.floor() as usize;
                    if (y - i as f64 - 0.5).abs() < 0.01 {
                        yl.get(i).cloned().unwrap_or_default()
                    } else {
                        String::new()
                    }
                })
                .x_desc(axes.0.as_str())
                .y_desc(axes.1.as_str())
                .label_style((FONT, 13))
                .axis_desc_style((FONT, 14))
                .draw()
                .map_err(err)?;
            for (r, row) in values.iter().enumerate() {
                for (c, v) in row.iter().enumerate() {
                    let Some(v) = *v else { continue };
                    let f = if hi > lo { (v - lo) / (hi - lo) } else { 0.0 };
                    let (x, y) = (c as f64, r as f64);
                    chart
                        .draw_series(std::iter::once(Rectangle::new(
                            [(x, y), (x + 1.0, y + 1.0)],
                            heat_color(f).filled(),
                        )))
                        .map_err(err)?;
                    let ink = if f > 0.6 { WHITE } else { BLACK };
                    chart
                        .draw_series(std::iter::once(Text::new(
                            format!("{v:.1}"),
                            (x + 0.5, y + 0.5),
                            (FONT, 14)
                                .into_font()
                                .color(&ink)
                                .pos(Pos::new(HPos::Center, VPos::Center)),
                        )))
                        .map_err(err)?;
                }
            }
        }
        Plot::Time {
            title,
            series,
            hlines,
            vlines,
            y_max,
            y_desc,
        } => {
            let t1 = series
                .iter()
                .flat_map(|s| s.pts.iter().map(|p| p.0))
                .fold(1.0f64, f64::max);
            let mut chart = ChartBuilder::on(root)
                .caption(title, (FONT, 20))
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(58)
                .build_cartesian_2d(0.0..t1, 0.0..*y_max)
                .map_err(err)?;
            chart
                .configure_mesh()
                .x_desc("time (s)")
                .y_desc(y_desc.as_str())
                .x_label_formatter(&|v| format!("{v:.0}"))
                .y_label_formatter(&|v| format!("{v:.0}"))
                .label_style((FONT, 13))
                .axis_desc_style((FONT, 14))
                .light_line_style(RGBColor(246, 246, 246))
                .draw()
                .map_err(err)?;
            for &x in vlines {
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![(x, 0.0), (x, *y_max)],
                        RGBColor(220, 60, 60).mix(0.5),
                    )))
                    .map_err(err)?;
            }
            for s in series {
                draw_series(&mut chart, s)?;
            }
            for (y, name) in hlines {
                let c = RGBColor(200, 30, 30);
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![(0.0, *y), (t1, *y)],
                        c.stroke_width(2),
                    )))
                    .map_err(err)?
                    .label(name.clone())
                    .legend(move |(x, yy)| {
                        PathElement::new(vec![(x, yy), (x + 18, yy)], c.stroke_width(2))
                    });
            }
            draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        }
    }
    Ok(())
}

/// At most about `max` of `points`, evenly spaced, in order (what a figure needs of a
/// long run).
pub fn thin<T>(points: impl Iterator<Item = T>, max: usize) -> Vec<T> {
    let all: Vec<T> = points.collect();
    let step = all.len().div_ceil(max.max(1)).max(1);
    all.into_iter().step_by(step).collect()
}

/// Draws `plot` to `dir/name.svg` and `dir/name.png`; returns the SVG text.
pub fn save(dir: &Path, name: &str, size: (u32, u32), plot: &Plot) -> Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        draw_plot(&root, plot)?;
        root.present().map_err(err)?;
    }
    crate::files::write(&dir.join(format!("{name}.svg")), &svg)?;
    let png = dir.join(format!("{name}.png"));
    {
        let root = BitMapBackend::new(&png, size).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        draw_plot(&root, plot)?;
        root.present()
            .map_err(|e| anyhow!("{}: {e:?}", png.display()))?;
    }
    Ok(svg)
}
