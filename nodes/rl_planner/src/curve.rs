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
        "update,env_steps,learning_rate,episodes,mean_return,train_success_rate,mean_episode_length,policy_loss,value_loss,entropy,approx_kl,clip_fraction,std,eval_success_rate,eval_final_distance,wall_s"
    )?;
    for u in updates {
        let e = evaluations.iter().find(|e| e.env_steps == u.env_steps);
        writeln!(
            f,
            "{},{},{:.3e},{},{:.3},{:.4},{:.2},{:.5},{:.5},{:.4},{:.5},{:.4},{:.4},{},{},{}",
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
        )?;
    }
    f.flush()
}

pub fn draw_png(
    _path: &Path,
    _title: &str,
    _updates: &[UpdateStats],
    _evaluations: &[EvaluationPoint],
) -> Result<(), String> {
    Err("not yet".into())
}
