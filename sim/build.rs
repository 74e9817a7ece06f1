//! Compiles the C shim for the variadic fmi2 logger callback (see `src/fmi/logger.c`).

fn main() {
    println!("cargo:rerun-if-changed=src/fmi/logger.c");
    cc::Build::new()
        .file("src/fmi/logger.c")
        .warnings(true)
        .compile("gaitfmu_fmi2_logger");
}
