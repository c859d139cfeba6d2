//! The training curve: a CSV row per update (with the evaluation when one ran), and
//! a PNG of success rate and return against env steps.

use std::io::Write;
use std::path::Path;

use crate::ppo::UpdateStats;
use crate::training::EvaluationPoint;

pub fn write_csv(
    path: &Path,
    updates: &[UpdateStats],
    evaluations: &[EvaluationPoint],
) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(
        f,
        "update,env_steps,learning_rate,episodes,mean_return,train_success_rate,mean_episode_length,policy_loss,value_loss,entropy,approx_kl,clip_fraction,std,eval_success_rate,eval_final_distance,wall_s,imitation_weight,imitation_loss"
    )?;
    for u in updates {
        let e = evaluations.iter().find(|e| e.env_steps == u.env_steps);
        writeln!(
            f,
            "{},{},{:.3e},{},{:.3},{:.4},{:.2},{:.5},{:.5},{:.4},{:.5},{:.4},{:.4},{},{},{},{:.4},{:.5}",
            u.update,
            u.env_steps,
            u.learning_rate,
            u.episodes,
            u.mean_return,
            u.success_rate,
            u.mean_episode_length,
            u.policy_loss,
            u.value_loss,
            u.entropy,
            u.approx_kl,
            u.clip_fraction,
            u.std,
            e.map(|e| format!("{:.4}", e.success_rate))
                .unwrap_or_default(),
            e.map(|e| format!("{:.4}", e.mean_final_distance))
                .unwrap_or_default(),
            e.map(|e| format!("{:.2}", e.wall_s)).unwrap_or_default(),
            u.imitation_weight,
            u.imitation_loss,
        )?;
    }
    f.flush()
}

/// The fonts tried for the labels; without one the plot is drawn unlabelled.
const FONTS: [&str; 3] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
];

/// Registers a DejaVu font for plot labels once per process; false when none is installed.
pub fn register_font() -> bool {
    use std::sync::OnceLock;
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    *REGISTERED.get_or_init(|| {
        let Some(bytes) = FONTS.iter().find_map(|p| std::fs::read(p).ok()) else {
            return false;
        };
        // plotters keeps fonts for the process's lifetime.
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        plotters::style::register_font("sans-serif", plotters::style::FontStyle::Normal, bytes)
            .is_ok()
    })
}

fn steps_label(steps: &f64) -> String {
    format!("{:.0}k", steps / 1000.0)
}

/// Two panels over env steps: evaluation success (deterministic) and training return.
pub fn draw_png(
    path: &Path,
    title: &str,
    updates: &[UpdateStats],
    evaluations: &[EvaluationPoint],
) -> Result<(), String> {
    use plotters::prelude::*;
    let labels = register_font();
    let err = |e: &dyn std::fmt::Display| e.to_string();
    let root = BitMapBackend::new(path, (1000, 420)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let (left, right) = root.split_horizontally(500);
    let max_steps = updates.last().map(|u| u.env_steps).unwrap_or(1).max(1) as f64;

    let mut chart = ChartBuilder::on(&left);
    chart.margin(12).x_label_area_size(36).y_label_area_size(48);
    if labels {
        chart.caption(format!("{title}: evaluation success"), ("sans-serif", 18));
    }
    let mut chart = chart
        .build_cartesian_2d(0.0..max_steps, 0.0..1.05)
        .map_err(|e| err(&e))?;
    let mut mesh = chart.configure_mesh();
    if labels {
        mesh.x_desc("env steps")
            .y_desc("success rate")
            .x_label_formatter(&steps_label);
    } else {
        mesh.disable_x_mesh().disable_y_mesh();
    }
    mesh.draw().map_err(|e| err(&e))?;
    chart
        .draw_series(LineSeries::new(
            evaluations
                .iter()
                .map(|e| (e.env_steps as f64, e.success_rate)),
            BLUE.stroke_width(2),
        ))
        .map_err(|e| err(&e))?;
    for th in crate::training::THRESHOLDS {
        chart
            .draw_series(LineSeries::new(
                [(0.0, th), (max_steps, th)],
                RGBColor(200, 200, 200),
            ))
            .map_err(|e| err(&e))?;
    }

    let returns: Vec<(f64, f64)> = updates
        .iter()
        .filter(|u| u.mean_return.is_finite())
        .map(|u| (u.env_steps as f64, u.mean_return))
        .collect();
    let (lo, hi) = returns
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &(_, r)| {
            (lo.min(r), hi.max(r))
        });
    let (lo, hi) = if lo.is_finite() && hi > lo {
        (lo, hi)
    } else {
        (-1.0, 1.0)
    };
    let mut chart = ChartBuilder::on(&right);
    chart.margin(12).x_label_area_size(36).y_label_area_size(56);
    if labels {
        chart.caption("training episode return", ("sans-serif", 18));
    }
    let mut chart = chart
        .build_cartesian_2d(0.0..max_steps, lo..hi)
        .map_err(|e| err(&e))?;
    let mut mesh = chart.configure_mesh();
    if labels {
        mesh.x_desc("env steps")
            .y_desc("mean return")
            .x_label_formatter(&steps_label)
            .y_label_formatter(&|v| format!("{v:.0}"));
    } else {
        mesh.disable_x_mesh().disable_y_mesh();
    }
    mesh.draw().map_err(|e| err(&e))?;
    chart
        .draw_series(LineSeries::new(returns, RED.stroke_width(2)))
        .map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}
