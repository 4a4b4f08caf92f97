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

/// The x86 features of [`required_features`]'s list that this build is compiled for (what
/// `luch bench --json` records as the build's ISA features).
#[cfg(target_arch = "x86_64")]
pub fn compiled_features() -> Vec<&'static str> {
    macro_rules! feat {
        ($($name:tt),*) => {
            vec![$( ($name, cfg!(target_feature = $name)) ),*]
        };
    }
    feat!(
        "sse4.1", "sse4.2", "popcnt", "avx", "avx2", "fma", "bmi1", "bmi2", "lzcnt", "f16c",
        "avx512f", "avx512dq", "avx512cd", "avx512bw", "avx512vl"
    )
    .into_iter()
    .filter(|&(_, on)| on)
    .map(|(n, _)| n)
    .collect()
}

/// Not x86: no list of features is kept.
#[cfg(not(target_arch = "x86_64"))]
pub fn compiled_features() -> Vec<&'static str> {
    Vec::new()
}

/// The commit the binary was built from (`git describe --always --tags` at build time,
/// build.rs), or "unknown" outside a git checkout.
pub fn commit() -> &'static str {
    option_env!("LUCH_GIT_DESCRIBE").unwrap_or("unknown")
}

/// This machine's CPU model (Linux: /proc/cpuinfo's first `model name`), or "unknown".
pub fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "unknown".to_string())
}

/// Logical CPUs this process may run on (`std::thread::available_parallelism`; 1 if unknown).
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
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
