//! Two `f64` lanes for the element kernels.
//!
//! A kernel written over [`Real`] runs on `f64` (one element) or on [`F2`] (two elements in the
//! lanes of one 128-bit vector, which every x86-64 and aarch64 machine has). Each lane does the
//! same IEEE operations in the same order as the scalar code, with no fused multiply-add, so a
//! result does not depend on which of the two ran it: the bytes of a run stay the same.
//!
//! The compiler does not vectorise the element loops by itself (the elements' data are
//! interleaved and the loop bodies long); with the lanes spelled out it emits packed
//! arithmetic. The triangle kernel (its stage about −20 % in the first 10,000 steps of the
//! granite UCS run) and the integrator (about −30 %) gain from it. The cohesive kernel's
//! pre-peak path did not: two joints at once ran out of vector registers
//! and spilled, and computing both sides of its compression branch cost more than the branch.

use std::ops::{Add, Mul, Neg, Sub};

/// A number type the element kernels are written over: `f64` or [`F2`].
pub trait Real:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Neg<Output = Self>
{
    /// Every lane `v`.
    fn splat(v: f64) -> Self;
    /// Lane by lane: `a` where `self > 0`, else `b`.
    fn if_positive(self, a: Self, b: Self) -> Self;
}

impl Real for f64 {
    #[inline(always)]
    fn splat(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn if_positive(self, a: Self, b: Self) -> Self {
        if self > 0.0 { a } else { b }
    }
}

/// Two `f64` lanes.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[repr(C, align(16))]
pub struct F2(pub [f64; 2]);

macro_rules! lanewise {
    ($tr:ident, $f:ident, $op:tt) => {
        impl $tr for F2 {
            type Output = F2;
            #[inline(always)]
            fn $f(self, o: F2) -> F2 {
                F2([self.0[0] $op o.0[0], self.0[1] $op o.0[1]])
            }
        }
    };
}
lanewise!(Add, add, +);
lanewise!(Sub, sub, -);
lanewise!(Mul, mul, *);

impl Neg for F2 {
    type Output = F2;
    #[inline(always)]
    fn neg(self) -> F2 {
        F2([-self.0[0], -self.0[1]])
    }
}

impl Real for F2 {
    #[inline(always)]
    fn splat(v: f64) -> Self {
        F2([v, v])
    }
    #[inline(always)]
    fn if_positive(self, a: Self, b: Self) -> Self {
        F2([
            self.0[0].if_positive(a.0[0], b.0[0]),
            self.0[1].if_positive(a.0[1], b.0[1]),
        ])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lanes_do_what_the_scalar_does() {
        let (a, b) = (F2([1.5, -3.0]), F2([0.25, 7.0]));
        assert_eq!(a + b, F2([1.75, 4.0]));
        assert_eq!(a - b, F2([1.25, -10.0]));
        assert_eq!(a * b, F2([0.375, -21.0]));
        assert_eq!(-a, F2([-1.5, 3.0]));
        assert_eq!(F2::splat(2.0), F2([2.0, 2.0]));
        assert_eq!(a.if_positive(a, b), F2([1.5, 7.0]));
        // Zero is not positive, and the sign of a zero survives a select.
        assert_eq!(
            F2([0.0, 1.0])
                .if_positive(F2::splat(1.0), F2([-0.0, 2.0]))
                .0[0]
                .to_bits(),
            (-0.0f64).to_bits()
        );
    }
}
