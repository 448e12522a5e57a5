//! The hot passes compiled twice: for the baseline x86-64 the build targets, and for x86-64-v3
//! (AVX2, FMA, BMI), taken when the CPU has it. Decided once per pass, not per contact.
//!
//! Results do not depend on the choice: the v3 copy has the same IEEE operations in the same
//! order (Rust never fuses a multiply and an add unless asked with `mul_add`, which the engine
//! does not use); only the encoding differs (three-operand VEX forms, wider registers where the
//! compiler pairs lanes, `tzcnt`). Measured on the bench cases, one thread: 2D 2498 -> 2622
//! steps/s, 3D 127 -> 138 (with LTO and one codegen unit).
//! Not built with `-C target-cpu=native`: on this Zen 2 that emits SSE4a `insertq` next to AVX
//! code, and the 3D integrator ran 7x slower.

use std::sync::atomic::{AtomicBool, Ordering};

static BASELINE_ONLY: AtomicBool = AtomicBool::new(false);

/// Runs the baseline copies even on a CPU with v3, from the next pass on (for the test that
/// compares the two; the results are the same either way).
pub fn set_baseline_only(on: bool) {
    BASELINE_ONLY.store(on, Ordering::Relaxed);
}

/// Whether the v3 copies run: the CPU has them (cached by the standard library after the first
/// ask) and `set_baseline_only` has not turned them off.
#[inline]
pub fn has_v3() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        !BASELINE_ONLY.load(Ordering::Relaxed)
            && std::arch::is_x86_feature_detected!("avx")
            && std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma")
            && std::arch::is_x86_feature_detected!("bmi1")
            && std::arch::is_x86_feature_detected!("bmi2")
            && std::arch::is_x86_feature_detected!("lzcnt")
            && std::arch::is_x86_feature_detected!("popcnt")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// For a test of the v3 copies or the AVX lanes: true (with a note) when this CPU has no v3, so
/// the test has nothing to check; a failure instead when `DEMPAR_REQUIRE_V3` is set (not empty,
/// not 0), as `tests/isa.rs` does.
#[cfg(test)]
pub(crate) fn skip_without_v3(test: &str) -> bool {
    if has_v3() {
        return false;
    }
    if std::env::var("DEMPAR_REQUIRE_V3").is_ok_and(|v| !v.is_empty() && v != "0") {
        panic!("{test}: DEMPAR_REQUIRE_V3 is set but this CPU has no x86-64-v3 (AVX2)");
    }
    let why = "this CPU has no x86-64-v3 (AVX2): the AVX lanes never run here";
    eprintln!("{test}: SKIPPED, {why}");
    // Listed at the end of `make test` (see tests/common, `skipped`).
    if let Some(path) = std::env::var_os("DEMPAR_SKIP_LOG").filter(|p| !p.is_empty()) {
        use std::io::Write;
        if let Ok(mut f) = std::fs::OpenOptions::new().create(true).append(true).open(path) {
            let _ = writeln!(f, "{test}: {why}");
        }
    }
    true
}

/// Defines `$name` that runs the `#[inline(always)]` function `$body` (same signature) compiled
/// for v3 when `has_v3()`, else for the baseline, each copy its own non-inlined function.
/// `= body with lanes;`: the body also takes the four-lane type as its last generic parameter,
/// `lanes::F4` (SSE2 pairs) in the baseline copy and `lanes::F4x` (one AVX register) in the v3 one.
macro_rules! two_isa_copies {
    (
        $(#[$meta:meta])*
        $vis:vis fn $name:ident $(<$($c:ident: $ct:path),*>)? ($($arg:ident: $ty:ty),* $(,)?) -> $ret:ty
            = $($body:ident)::+ $(with $lanes:ident)?;
    ) => {
        $(#[$meta])*
        #[inline(never)]
        $vis fn $name $(<$($c: $ct),*>)? ($($arg: $ty),*) -> $ret {
            #[cfg(target_arch = "x86_64")]
            {
                #[inline(never)]
                #[target_feature(enable = "avx,avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
                fn v3 $(<$($c: $ct),*>)? ($($arg: $ty),*) -> $ret {
                    $crate::isa::two_isa_copies!(@call [$($body)::+] [$($($c),*)?] [$($lanes)?] F4x ($($arg),*))
                }
                if $crate::isa::has_v3() {
                    // SAFETY: the CPU has every feature v3 was compiled for (checked just now).
                    return unsafe { v3 $(::<$($c),*>)? ($($arg),*) };
                }
            }
            $crate::isa::two_isa_copies!(@call [$($body)::+] [$($($c),*)?] [$($lanes)?] F4 ($($arg),*))
        }
    };
    (@call [$($body:ident)::+] [$($c:ident),*] [] $l:ident ($($arg:ident),*)) => {
        $($body)::+ ::<$($c),*> ($($arg),*)
    };
    (@call [$($body:ident)::+] [$($c:ident),*] [lanes] $l:ident ($($arg:ident),*)) => {
        $($body)::+ ::<$($c,)* $crate::lanes::$l> ($($arg),*)
    };
}
pub(crate) use two_isa_copies;
