//! Prints the LLM prompt and the offline plan for an instruction against the scene of the first
//! few-shot example: `cargo run -p task_planner --example show_prompt -- "把红色方块放到2号箱"`.

use task_planner::{OfflinePlanner, PromptTemplates, SafetyLimits};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let instruction = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "put the green block in the blue bin".to_owned());
    let templates = PromptTemplates::builtin()?;
    let scene = templates.few_shot[0].scene.clone();
    let limits = SafetyLimits::default();
    for m in templates.render(&scene, &limits, &instruction) {
        println!("===== {:?}\n{}\n", m.role, m.content);
    }
    match OfflinePlanner::new(limits).plan(&instruction, &scene) {
        Ok(plan) => println!(
            "===== offline plan\n{}",
            serde_json::to_string_pretty(&plan.to_llm_json())?
        ),
        Err(e) => println!("===== offline planner: {e}"),
    }
    Ok(())
}
