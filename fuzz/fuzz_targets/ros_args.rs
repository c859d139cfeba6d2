#![no_main]
// See arm_planner_fuzz::ros_args for what is checked.
libfuzzer_sys::fuzz_target!(|data: &[u8]| arm_planner_fuzz::ros_args(data));
