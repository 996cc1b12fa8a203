// The benchmark counts the heap allocations of the FMU's shared library by defining
// `malloc` and friends in the benchmark executable. The dynamic linker binds the FMU's
// calls to them only if the executable exports them, which --export-dynamic does.
fn main() {
    println!("cargo:rustc-link-arg-benches=-Wl,--export-dynamic");
    println!("cargo:rerun-if-changed=build.rs");
}
