//! Fuzz target `gmsh`: see `tests::fuzz_checks::gmsh` for what must hold.
#![no_main]

#[global_allocator]
static ALLOC: tests::fuzz_checks::CountingAlloc = tests::fuzz_checks::CountingAlloc;

libfuzzer_sys::fuzz_target!(|data: &[u8]| tests::fuzz_checks::gmsh(data));
