//! Builds the C shim of the native FMU host's logger (`csrc/fmi2_logger.c`):
//! FMI 2.0's logger callback is variadic, which stable Rust cannot define.

fn main() {
    println!("cargo::rerun-if-changed=csrc/fmi2_logger.c");
    cc::Build::new()
        .file("csrc/fmi2_logger.c")
        .warnings(true)
        .extra_warnings(true)
        .compile("settle_fmi2_logger");
}
