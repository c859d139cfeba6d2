//! PNG figures: per-method bars (ours beside the paper's, with the lower bound) and the
//! training curves of the policies each method uses.

use std::path::Path;

use plotters::prelude::*;

use crate::report::Report;

type DrawResult = Result<(), String>;

fn err(e: impl std::fmt::Display) -> String {
    e.to_string()
}

/// Three panels: path length, execution time, success rate.
pub fn draw_bars(path: &Path, report: &Report) -> DrawResult {
    let labels = rl_training::curve::register_font();
    let root = BitMapBackend::new(path, (1200, 420)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let panels = root.split_evenly((1, 3));
    let ours = RGBColor(31, 119, 180);
    let paper = RGBColor(190, 190, 190);
    type Pick = fn(&crate::report::MethodSummary) -> (Option<f64>, Option<f64>);
    let specs: [(&str, Pick, Option<f64>); 3] = [
        (
            "path length (m)",
            |m| {
                (
                    m.path_length.as_ref().map(|s| s.mean),
                    Some(m.paper.path_length),
                )
            },
            Some(report.straight_line),
        ),
        (
            "execution time (s)",
            |m| (m.elapsed.as_ref().map(|s| s.mean), Some(m.paper.elapsed)),
            Some(report.time_optimal),
        ),
        (
            "success (%)",
            |m| {
                (
                    Some(100.0 * m.success_rate),
                    m.paper.success_rate.map(|r| 100.0 * r),
                )
            },
            None,
        ),
    ];
    let n = report.summaries.len();
    for (area, (title, pick, bound)) in panels.iter().zip(specs) {
        let values: Vec<(Option<f64>, Option<f64>)> = report.summaries.iter().map(pick).collect();
        let top = values
            .iter()
            .flat_map(|(a, b)| [a.unwrap_or(0.0), b.unwrap_or(0.0)])
            .chain(bound)
            .fold(0.0, f64::max)
            .max(1e-6)
            * 1.3;
        let mut builder = ChartBuilder::on(area);
        builder
            .margin(14)
            .x_label_area_size(40)
            .y_label_area_size(48);
        if labels {
            builder.caption(title, ("sans-serif", 18));
        }
        let mut chart = builder
            .build_cartesian_2d(0f64..n as f64, 0f64..top)
            .map_err(err)?;
        if labels {
            let names: Vec<String> = report.summaries.iter().map(|m| m.label.clone()).collect();
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(n * 2 + 1)
                .x_label_formatter(&|x| {
                    let i = x.floor() as usize;
                    if (x - x.floor() - 0.5).abs() < 0.26 && i < names.len() {
                        names[i].clone()
                    } else {
                        String::new()
                    }
                })
                .draw()
                .map_err(err)?;
        }
        for (i, (ours_v, paper_v)) in values.iter().enumerate() {
            let x = i as f64;
            if let Some(v) = ours_v {
                chart
                    .draw_series([Rectangle::new(
                        [(x + 0.12, 0.0), (x + 0.5, *v)],
                        ours.filled(),
                    )])
                    .map_err(err)?;
            }
            if let Some(v) = paper_v {
                chart
                    .draw_series([Rectangle::new(
                        [(x + 0.5, 0.0), (x + 0.88, *v)],
                        paper.filled(),
                    )])
                    .map_err(err)?;
            }
        }
        if let Some(b) = bound {
            let series = chart
                .draw_series(LineSeries::new(
                    [(0.0, b), (n as f64, b)],
                    RED.stroke_width(2),
                ))
                .map_err(err)?;
            if labels {
                series
                    .label("lower bound")
                    .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], RED.stroke_width(2)));
            }
        }
        if labels {
            chart
                .draw_series([Rectangle::new([(0.0, 0.0), (0.0, 0.0)], ours.filled())])
                .map_err(err)?
                .label("ours")
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], ours.filled()));
            chart
                .draw_series([Rectangle::new([(0.0, 0.0), (0.0, 0.0)], paper.filled())])
                .map_err(err)?
                .label("paper")
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 12, y + 5)], paper.filled())
                });
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .map_err(err)?;
        }
    }
    root.present().map_err(err)
}

/// Evaluation success over env steps, one line per policy, from the training-curve CSVs
/// that ship beside the policies (rl_planner's curve format).
pub fn draw_training(path: &Path, curves: &[(String, Vec<(f64, f64)>)]) -> DrawResult {
    let labels = rl_training::curve::register_font();
    let root = BitMapBackend::new(path, (800, 450)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let max_x = curves
        .iter()
        .flat_map(|(_, c)| c.iter().map(|p| p.0))
        .fold(1.0, f64::max);
    let mut builder = ChartBuilder::on(&root);
    builder
        .margin(16)
        .x_label_area_size(40)
        .y_label_area_size(50);
    if labels {
        builder.caption(
            "training: deterministic evaluation success",
            ("sans-serif", 20),
        );
    }
    let mut chart = builder
        .build_cartesian_2d(0f64..max_x, 0f64..1.05)
        .map_err(err)?;
    if labels {
        chart
            .configure_mesh()
            .x_desc("env steps")
            .y_desc("success rate")
            .x_label_formatter(&|x| format!("{:.0}k", x / 1000.0))
            .draw()
            .map_err(err)?;
    }
    let colors = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
    ];
    for (k, (name, points)) in curves.iter().enumerate() {
        let color = colors[k % colors.len()];
        let series = chart
            .draw_series(LineSeries::new(
                points.iter().copied(),
                color.stroke_width(2),
            ))
            .map_err(err)?;
        if labels {
            series.label(name.as_str()).legend(move |(x, y)| {
                PathElement::new([(x, y), (x + 16, y)], color.stroke_width(2))
            });
        }
    }
    if labels {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .position(SeriesLabelPosition::LowerRight)
            .draw()
            .map_err(err)?;
    }
    root.present().map_err(err)
}

/// (env_steps, eval_success_rate) rows of an rl_planner training-curve CSV.
pub fn read_curve(path: &Path) -> Result<Vec<(f64, f64)>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or_else(|| format!("{}: no column {name}", path.display()))
    };
    let (xs, ys) = (col("env_steps")?, col("eval_success_rate")?);
    Ok(lines
        .filter_map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let x = f.get(xs)?.parse::<f64>().ok()?;
            let y = f.get(ys)?.parse::<f64>().ok()?;
            Some((x, y))
        })
        .collect())
}
