//! The build script of every package whose binaries or tests link libtorch (through tch):
//! bakes libtorch's folder into their RUNPATH, so nodes, benchmarks and tests run without
//! LD_LIBRARY_PATH (libcudart/libcupti are then found through libtorch's own). Each such
//! package depends on torch-sys directly, so that this script receives
//! DEP_TCH_LIBTORCH_LIB.

fn main() {
    println!("cargo:rerun-if-env-changed=DEP_TCH_LIBTORCH_LIB");
    if let Ok(lib) = std::env::var("DEP_TCH_LIBTORCH_LIB") {
        println!("cargo:rustc-link-arg=-Wl,-rpath,{lib}");
    }
}
