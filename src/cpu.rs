//! Start-up check: refuse clearly, instead of dying on SIGILL, when this CPU lacks an
//! instruction set the binary was compiled for (see ARCHITECTURE.md, "Width policy").

/// The x86 features this build may use, each with `true` when it is compiled in but missing
/// on this CPU.
#[cfg(target_arch = "x86_64")]
pub fn required_features() -> Vec<(&'static str, bool)> {
    macro_rules! feat {
        ($($name:tt),*) => {
            vec![$( ($name, cfg!(target_feature = $name) && !std::arch::is_x86_feature_detected!($name)) ),*]
        };
    }
    feat!(
        "sse4.1", "sse4.2", "popcnt", "avx", "avx2", "fma", "bmi1", "bmi2", "lzcnt", "f16c",
        "avx512f", "avx512dq", "avx512cd", "avx512bw", "avx512vl"
    )
}

/// `Err` with a message naming every compiled-in feature this CPU lacks.
pub fn check() -> Result<(), String> {
    #[cfg(target_arch = "x86_64")]
    {
        let missing: Vec<&str> = required_features()
            .into_iter()
            .filter(|&(_, missing)| missing)
            .map(|(n, _)| n)
            .collect();
        if !missing.is_empty() {
            return Err(format!(
                "this luch binary was built for a CPU with {} ({}-lane SIMD), which this CPU lacks; \
                 rebuild on this machine (cargo build --release uses target-cpu=native) or build \
                 with RUSTFLAGS=\"-C target-cpu=x86-64-v3\" for AVX2",
                missing.join(", "),
                luch_kernels::simd::LANES
            ));
        }
    }
    Ok(())
}

/// One line describing the build: ISA and lane count.
pub fn describe() -> String {
    format!(
        "{} build, LANES = {}",
        luch_kernels::simd::ISA,
        luch_kernels::simd::LANES
    )
}

#[cfg(test)]
mod tests {
    #[test]
    fn this_machine_runs_this_build() {
        // The test binary itself runs here, so every compiled-in feature must be present.
        assert_eq!(super::check(), Ok(()));
    }
}
