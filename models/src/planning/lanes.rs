//! A forward-mode dual number with a fixed number of derivative lanes
//! stored as a plain vector: x = re + Σ_k eps_k ε_k. The planner's
//! Jacobians take one lane per column, its Hessians one per column of a
//! row (under a dual number along the row's variable).
//!
//! num-dual's own vector dual keeps its derivative part as an `Option` of
//! a matrix, so that every operation branches on it; this one has the
//! lanes always, so that an operation is straight-line arithmetic on a
//! short vector. num-dual's macros give it every function of
//! [`DualNum`] from its chain rule, and its products and quotients are
//! num-dual's scalar ones term for term, so each lane carries the bits a
//! scalar dual number along that lane would.

use std::fmt;
use std::iter::{Product, Sum};
use std::ops::{
    Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Rem, RemAssign, Sub, SubAssign,
};

use nalgebra::allocator::Allocator;
use nalgebra::{Const, DefaultAllocator, Dim, OVector, Scalar, U1};
use num_dual::{
    DualNum, DualNumFloat, DualStruct, chain_rule, first, forward_binop, impl_add_sub_rem,
    impl_assign_ops, impl_comparisons, impl_derivatives, impl_dual, impl_dual_struct,
    impl_first_derivatives, impl_float_const, impl_from_f, impl_from_primitive, impl_inv,
    impl_iterator, impl_neg, impl_num, impl_scalar_op, impl_signed, impl_zero_one, second, third,
    zeroth,
};
use num_traits::{FloatConst, FromPrimitive, Inv, Num, One, Signed, Zero};

/// The derivative part of [`Lanes`]: a vector with the arithmetic
/// num-dual's macros ask of a derivative (sums, negation, scaling by a
/// number or a reference to one).
#[derive(Clone, Debug, PartialEq)]
pub struct Derivatives<T: Scalar, D: Dim>(pub OVector<T, D>)
where
    DefaultAllocator: Allocator<D>;

impl<T: Scalar + Copy, const N: usize> Copy for Derivatives<T, Const<N>> {}

/// `Derivatives ∘ &Derivatives` and `Derivatives ∘= Derivatives`, entry by
/// entry, for a sum or a difference.
macro_rules! entrywise {
    ($op:ident, $method:ident, $assign:ident, $assign_method:ident, $symbol:tt) => {
        impl<T: DualNum, D: Dim> $op<&Derivatives<T, D>> for Derivatives<T, D>
        where
            DefaultAllocator: Allocator<D>,
        {
            type Output = Self;
            #[inline]
            fn $method(self, other: &Self) -> Self {
                Derivatives(self.0 $symbol &other.0)
            }
        }

        impl<T: DualNum, D: Dim> $assign for Derivatives<T, D>
        where
            DefaultAllocator: Allocator<D>,
        {
            #[inline]
            fn $assign_method(&mut self, other: Self) {
                self.0 = self.0.clone() $symbol other.0;
            }
        }
    };
}

entrywise!(Add, add, AddAssign, add_assign, +);
entrywise!(Sub, sub, SubAssign, sub_assign, -);

impl<T: DualNum, D: Dim> Neg for Derivatives<T, D>
where
    DefaultAllocator: Allocator<D>,
{
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        Derivatives(-self.0)
    }
}

impl<T: DualNum, D: Dim> Mul<T> for Derivatives<T, D>
where
    DefaultAllocator: Allocator<D>,
{
    type Output = Self;
    #[inline]
    fn mul(self, factor: T) -> Self {
        Derivatives(self.0.map(|e| e * factor.clone()))
    }
}

impl<T: DualNum, D: Dim> Mul<&T> for Derivatives<T, D>
where
    DefaultAllocator: Allocator<D>,
{
    type Output = Self;
    #[inline]
    fn mul(self, factor: &T) -> Self {
        self * factor.clone()
    }
}

impl<T: DualNum, D: Dim> MulAssign<T> for Derivatives<T, D>
where
    DefaultAllocator: Allocator<D>,
{
    #[inline]
    fn mul_assign(&mut self, factor: T) {
        self.0.apply(|e| *e = e.clone() * factor.clone());
    }
}

impl<T: DualNum, D: Dim> DivAssign<T> for Derivatives<T, D>
where
    DefaultAllocator: Allocator<D>,
{
    #[inline]
    fn div_assign(&mut self, divisor: T) {
        self.0.apply(|e| *e = e.clone() / divisor.clone());
    }
}

/// re + Σ_k eps_k ε_k over the lanes `D`.
#[derive(Clone, Debug)]
pub struct Lanes<T: Scalar, D: Dim>
where
    DefaultAllocator: Allocator<D>,
{
    /// The value.
    pub re: T,
    /// The derivative along each lane.
    pub eps: Derivatives<T, D>,
}

impl<T: Scalar + Copy, const N: usize> Copy for Lanes<T, Const<N>> {}

impl<T: DualNum, D: Dim> Lanes<T, D>
where
    DefaultAllocator: Allocator<D>,
{
    /// The number from its parts.
    #[inline]
    pub fn new(re: T, eps: Derivatives<T, D>) -> Self {
        Lanes { re, eps }
    }

    /// The number re with zero derivatives (the lanes of a fixed size D;
    /// none for a dynamic one).
    #[inline]
    pub fn from_re(re: T) -> Self {
        let lanes = D::from_usize(D::try_to_usize().unwrap_or(0));
        Lanes::new(
            re,
            Derivatives(OVector::from_element_generic(lanes, U1, T::zero())),
        )
    }

    /// f(x) from f(re) and f′(re).
    #[inline]
    fn chain_rule(&self, f0: T, f1: T) -> Self {
        Lanes::new(f0, self.eps.clone() * f1)
    }
}

impl<T: DualNum, D: Dim> Mul<&Lanes<T, D>> for &Lanes<T, D>
where
    DefaultAllocator: Allocator<D>,
{
    type Output = Lanes<T, D>;
    #[inline]
    fn mul(self, other: &Lanes<T, D>) -> Lanes<T, D> {
        Lanes::new(
            self.re.clone() * other.re.clone(),
            self.eps.clone() * other.re.clone() + &(other.eps.clone() * self.re.clone()),
        )
    }
}

impl<T: DualNum, D: Dim> Div<&Lanes<T, D>> for &Lanes<T, D>
where
    DefaultAllocator: Allocator<D>,
{
    type Output = Lanes<T, D>;
    #[inline]
    fn div(self, other: &Lanes<T, D>) -> Lanes<T, D> {
        let inv = other.re.recip();
        Lanes::new(
            self.re.clone() * inv.clone(),
            (self.eps.clone() * other.re.clone() - &(other.eps.clone() * self.re.clone()))
                * inv.clone()
                * inv,
        )
    }
}

impl<T: DualNum, D: Dim> fmt::Display for Lanes<T, D>
where
    DefaultAllocator: Allocator<D>,
{
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "{}", self.re)?;
        for (k, e) in self.eps.0.iter().enumerate() {
            write!(f, " + {e}ε{k}")?;
        }
        Ok(())
    }
}

impl_first_derivatives!(Lanes, [eps], [D], [D]);
impl_dual!(Lanes, [eps], [D], [D]);

#[cfg(test)]
mod tests {
    use num_dual::Dual64;

    use super::*;

    /// A function of three variables through every kind of operation the
    /// dynamics uses: sums, products and quotients of numbers and with
    /// constants, negation, powers, roots and the elementary functions.
    fn f<D: DualNum<Primitive = f64> + Copy>(x: [D; 3]) -> D {
        let [a, b, c] = x;
        let s = (a * b).sin() + c.cos() * 2.5 - (a / c).sqrt();
        let t = (b.powi(3) - a * 0.5).exp() / (c * c + 1.0);
        -(s * t) + a.atan2(b) + (b + 0.25).ln() * c.tanh()
    }

    #[test]
    fn each_lane_carries_the_bits_of_a_scalar_dual_number_along_it() {
        let x = [0.7, 1.3, 0.4];
        let seeded: [Lanes<f64, Const<3>>; 3] = std::array::from_fn(|i| {
            let mut v = Lanes::from_re(x[i]);
            v.eps.0[i] = 1.0;
            v
        });
        let lanes = f(seeded);
        for lane in 0..3 {
            let scalar = f(std::array::from_fn(|i| {
                Dual64::new(x[i], if i == lane { 1.0 } else { 0.0 })
            }));
            assert_eq!(lanes.re, scalar.re);
            assert_eq!(lanes.eps.0[lane], scalar.eps, "lane {lane}");
        }
    }
}
