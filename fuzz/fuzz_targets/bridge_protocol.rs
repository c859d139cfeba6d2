#![no_main]
// See arm_planner_fuzz::bridge_protocol for what is checked.
libfuzzer_sys::fuzz_target!(|data: &[u8]| arm_planner_fuzz::bridge_protocol(data));
