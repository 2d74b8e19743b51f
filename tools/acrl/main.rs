//! The `acrl` executable: every command and every pipeline role.

fn main() -> std::process::ExitCode {
    if let Some(missing) = missing_cpu_feature() {
        eprintln!(
            "acrl: this build needs {missing}, which this CPU lacks; \
             rebuild with RUSTFLAGS=\"-C target-cpu=x86-64\" (see .cargo/config.toml)"
        );
        return std::process::ExitCode::FAILURE;
    }
    acrl::cli::main()
}

/// A CPU feature the build was compiled for that this CPU lacks. Asked of the CPU itself
/// (CPUID leaf 7, EBX bit 5): `is_x86_feature_detected!` answers from the build's own target
/// features, so it would say yes without asking.
fn missing_cpu_feature() -> Option<&'static str> {
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    {
        let leaf7 = std::arch::x86_64::__cpuid_count(7, 0);
        if leaf7.ebx & (1 << 5) == 0 {
            return Some("AVX2 (x86-64-v3)");
        }
    }
    None
}
