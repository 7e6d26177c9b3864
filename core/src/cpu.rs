//! The instruction set a binary was built for, and whether this CPU has it.
//!
//! The default build runs on every x86-64 CPU. A build for a newer level
//! (`RUSTFLAGS="-C target-cpu=x86-64-v3"`: AVX2, FMA, BMI, from 2013–2015 on) writes the same
//! bytes for every scene: Rust contracts no multiply-add into a fused one and reorders no float
//! sum, whatever the target, so every IEEE operation and its rounding stay as they were, only in
//! wider or newer instructions (README, "Performance": checked on the check set, and how much
//! faster it is). A CPU without those instructions cannot run such a binary, so the binaries call
//! [`check`] first and stop with the missing features named.
//!
//! The check itself is built for the same level. In the `x86-64-v3` build its code uses no
//! AVX2, FMA or BMI instruction, only AVX's 128-bit moves (read in the disassembly), so a CPU
//! with AVX but without the rest gets the message; one without AVX at all may stop on its first
//! instruction ("Illegal instruction") before the check can speak.

/// The x86-64 features this build was compiled to use, as `(name, present on this CPU)`, for
/// the features beyond the baseline that a `target-cpu` level turns on (empty for a baseline
/// build, and on other architectures). Presence is read from `cpuid` itself:
/// `is_x86_feature_detected!` answers yes for any feature the build enables, whatever the CPU.
pub fn built_features() -> Vec<(&'static str, bool)> {
    let mut out = Vec::new();
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{__cpuid, __cpuid_count};
        // (leaf 1 ecx, leaf 7 ebx, leaf 0x8000_0001 ecx); leaf 7 only where the CPU has it.
        let max_leaf = __cpuid(0).eax;
        let l1 = __cpuid(1).ecx;
        let l7 = if max_leaf >= 7 {
            __cpuid_count(7, 0).ebx
        } else {
            0
        };
        let ext = if __cpuid(0x8000_0000).eax >= 0x8000_0001 {
            __cpuid(0x8000_0001).ecx
        } else {
            0
        };
        // AVX state is usable only where the OS saves it (OSXSAVE, leaf 1 ecx bit 27).
        let os_avx = l1 >> 27 & 1 == 1;
        let bit = |reg: u32, b: u32| reg >> b & 1 == 1;
        macro_rules! feature {
            ($($name:tt => $present:expr),* $(,)?) => {
                $(
                    if cfg!(target_feature = $name) {
                        out.push(($name, $present));
                    }
                )*
            };
        }
        feature!(
            "sse3" => bit(l1, 0),
            "ssse3" => bit(l1, 9),
            "sse4.1" => bit(l1, 19),
            "sse4.2" => bit(l1, 20),
            "popcnt" => bit(l1, 23),
            "cmpxchg16b" => bit(l1, 13),
            "avx" => bit(l1, 28) && os_avx,
            "avx2" => bit(l7, 5) && os_avx,
            "fma" => bit(l1, 12) && os_avx,
            "bmi1" => bit(l7, 3),
            "bmi2" => bit(l7, 8),
            "f16c" => bit(l1, 29),
            "lzcnt" => bit(ext, 5),
            "movbe" => bit(l1, 22),
            "xsave" => bit(l1, 26),
            "avx512f" => bit(l7, 16) && os_avx,
            "avx512dq" => bit(l7, 17) && os_avx,
            "avx512cd" => bit(l7, 28) && os_avx,
            "avx512bw" => bit(l7, 30) && os_avx,
            "avx512vl" => bit(l7, 31) && os_avx,
        );
    }
    out
}

/// A short name of what this build needs: the architecture (the baseline) or the features
/// beyond it.
pub fn build_level() -> String {
    level_of(&built_features())
}

fn level_of(features: &[(&'static str, bool)]) -> String {
    if features.is_empty() {
        return std::env::consts::ARCH.replace('_', "-");
    }
    format!("x86-64 + {}", names(features, |_| true))
}

/// The names of the `features` that `pick` selects, comma-separated. A plain loop of string
/// pushes: a collect over the list was vectorised with the very instructions whose absence the
/// message reports (an `x86-64-v4` build stopped on AVX-512 here instead of speaking).
fn names(features: &[(&'static str, bool)], pick: impl Fn(bool) -> bool) -> String {
    let mut out = String::new();
    for &(name, present) in features {
        if pick(present) {
            if !out.is_empty() {
                out.push_str(", ");
            }
            out.push_str(name);
        }
    }
    out
}

/// Ok when this CPU has every feature the build uses; otherwise the message to stop with.
pub fn check() -> Result<(), String> {
    check_features(&built_features())
}

/// [`check`] of `features` as [`built_features`] gives them.
fn check_features(features: &[(&'static str, bool)]) -> Result<(), String> {
    if features.iter().all(|f| f.1) {
        return Ok(());
    }
    Err(format!(
        "this binary was built for a newer CPU ({}) and this CPU lacks {}: rebuild it without \
         RUSTFLAGS=\"-C target-cpu=...\" (the default build runs on every x86-64 CPU and gives \
         the same results)",
        level_of(features),
        names(features, |present| !present)
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_feature_is_named_and_a_present_one_is_not() {
        let built = [
            ("avx", true),
            ("avx2", false),
            ("fma", false),
            ("bmi2", true),
        ];
        let e = check_features(&built).unwrap_err();
        assert!(e.contains("x86-64 + avx, avx2, fma, bmi2"), "{e}");
        assert!(e.contains("this CPU lacks avx2, fma:"), "{e}");
        assert!(e.contains("target-cpu"), "{e}");
        assert_eq!(check_features(&[("avx2", true), ("fma", true)]), Ok(()));
        assert_eq!(check_features(&[]), Ok(()));
    }

    #[test]
    fn the_machine_that_runs_the_tests_has_what_their_build_uses() {
        // Tests run where they were built: whatever the build uses, this CPU has.
        assert_eq!(check(), Ok(()));
        let level = build_level();
        if built_features().is_empty() {
            assert_eq!(level, std::env::consts::ARCH.replace('_', "-"));
        } else {
            assert!(level.starts_with("x86-64 + "), "{level}");
        }
    }
}
