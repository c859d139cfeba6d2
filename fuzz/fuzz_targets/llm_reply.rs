#![no_main]
// See arm_planner_fuzz::llm_reply for what is checked.
libfuzzer_sys::fuzz_target!(|data: &[u8]| arm_planner_fuzz::llm_reply(data));
