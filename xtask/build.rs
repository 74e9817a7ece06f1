//! xtask links the CPG and the plant FMU crates as libraries, for their variable tables. Both export the same
//! `fmi2*` entry points (each FMU is a shared library of its own, where that is what FMI asks for); xtask never
//! calls them, but which of the libraries' object files the linker pulls in depends on how rustc partitions them,
//! so two definitions can meet. Telling the linker to keep the first is safe here and only here: nothing in xtask
//! calls an `fmi2*` function (it reads the tables and packages the shared libraries that cargo builds).
fn main() {
    println!("cargo:rustc-link-arg=-Wl,--allow-multiple-definition");
}
