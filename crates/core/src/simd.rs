//! The CPU's vector level, detected once per process: every kernel that has an x86-64 form asks
//! [`level`] which to run, so that the choice is made in one place and the same way everywhere.
//!
//! Each kernel's plain and vector forms do the same IEEE operations in the same order, so the level
//! changes the speed, never the bits. A level implies the ones below it (every CPU with AVX-512F has
//! AVX2 and FMA), so a kernel asks for the least it needs: [`Level::has_avx2`],
//! [`Level::has_avx2_fma`] or [`Level::has_avx512`]. On other architectures the level is
//! [`Level::Scalar`] and only the plain forms are compiled.

use std::sync::OnceLock;

/// The vector instructions this CPU has, in increasing order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum Level {
    /// None that a kernel uses: the plain code, as the compiler makes it.
    Scalar,
    /// AVX2, without FMA.
    Avx2,
    /// AVX2 and FMA.
    Avx2Fma,
    /// AVX-512F, with AVX2 and FMA.
    Avx512,
}

impl Level {
    /// AVX2 (the 4-wide kernels without fused products).
    pub(crate) fn has_avx2(self) -> bool {
        self >= Level::Avx2
    }

    /// AVX2 and FMA.
    pub(crate) fn has_avx2_fma(self) -> bool {
        self >= Level::Avx2Fma
    }

    /// AVX-512F.
    pub(crate) fn has_avx512(self) -> bool {
        self >= Level::Avx512
    }

    /// The level of the features the CPU reports.
    fn detect() -> Level {
        #[cfg(target_arch = "x86_64")]
        {
            let avx2 = std::arch::is_x86_feature_detected!("avx2");
            let fma = std::arch::is_x86_feature_detected!("fma");
            let avx512 = std::arch::is_x86_feature_detected!("avx512f");
            match (avx2, fma, avx512) {
                (true, true, true) => Level::Avx512,
                (true, true, false) => Level::Avx2Fma,
                (true, false, _) => Level::Avx2,
                _ => Level::Scalar,
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        Level::Scalar
    }
}

/// This CPU's level, detected on the first call (the later ones are one atomic load).
pub(crate) fn level() -> Level {
    static LEVEL: OnceLock<Level> = OnceLock::new();
    *LEVEL.get_or_init(Level::detect)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The level is the features' own answer, and the order of the levels is the order of their
    /// features.
    #[test]
    fn the_level_is_what_the_cpu_reports() {
        let l = level();
        #[cfg(target_arch = "x86_64")]
        {
            let avx2 = std::arch::is_x86_feature_detected!("avx2");
            let fma = std::arch::is_x86_feature_detected!("fma");
            let avx512 = std::arch::is_x86_feature_detected!("avx512f");
            assert_eq!(l.has_avx2(), avx2, "{l:?}");
            assert_eq!(l.has_avx2_fma(), avx2 && fma, "{l:?}");
            assert_eq!(l.has_avx512(), avx2 && fma && avx512, "{l:?}");
        }
        #[cfg(not(target_arch = "x86_64"))]
        assert_eq!(l, Level::Scalar);
        assert!(!Level::Scalar.has_avx2() && Level::Avx2.has_avx2() && !Level::Avx2.has_avx2_fma());
        assert!(Level::Avx512.has_avx2() && Level::Avx512.has_avx2_fma() && !Level::Avx2Fma.has_avx512());
    }
}
