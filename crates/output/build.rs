//! Compiles `proto/dfacs.proto` and `proto/foxglove/Log.proto` with protox (pure Rust, no `protoc`): the
//! Rust message types come from prost-build, and the encoded
//! `FileDescriptorSet` (with `google/protobuf/timestamp.proto`) is written to
//! `OUT_DIR/dfacs_descriptor.bin`, embedded as the MCAP schema data.

use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!("cargo:rerun-if-changed=proto/dfacs.proto");
    println!("cargo:rerun-if-changed=proto/foxglove/Log.proto");
    println!("cargo:rerun-if-changed=build.rs");
    let out_dir = PathBuf::from(std::env::var_os("OUT_DIR").ok_or("OUT_DIR not set")?);

    let mut compiler = protox::Compiler::new(["proto"])?;
    // Source info keeps the .proto comments (which name each message's
    // units) in the descriptor a log embeds.
    compiler.include_imports(true).include_source_info(true);
    compiler.open_file("dfacs.proto")?;
    compiler.open_file("foxglove/Log.proto")?;
    std::fs::write(
        out_dir.join("dfacs_descriptor.bin"),
        compiler.encode_file_descriptor_set(),
    )?;

    // Timestamp maps to prost-types, reached through prost-reflect's
    // re-export so the crate needs no direct prost-types dependency.
    prost_build::Config::new()
        .prost_types_path("::prost_reflect::prost_types")
        .out_dir(&out_dir)
        .compile_fds(compiler.file_descriptor_set())?;
    Ok(())
}
