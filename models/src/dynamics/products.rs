//! The 3 × 3 and 3-vector products of the dynamics, written out.
//!
//! nalgebra's generic products suit any scalar, but for a dual number they
//! are not inlined and its matrix–vector product computes 1·a·x + 1·y
//! for every entry: multiplications by one that cost a full product of
//! dual numbers each. Written out, one product and one sum per term; the
//! terms are taken in nalgebra's order, so the results are nalgebra's.
//! A factor may be a plain `f64` (a robot's constants): a dual number
//! times an `f64` scales its parts, a fraction of a product of two dual
//! numbers, and gives the same value as the product with that constant
//! as a dual number.

use std::ops::Mul;

use nalgebra::{Matrix3, Vector3};

use super::Scalar;

/// A v, A of dual numbers or of constants.
#[inline]
pub(super) fn times<D, B>(a: &Matrix3<B>, v: &Vector3<D>) -> Vector3<D>
where
    D: Scalar + Mul<B, Output = D>,
    B: nalgebra::Scalar + Copy,
{
    combined(|r, c| a[(r, c)], v)
}

/// The vector of rows Σ_c entry(r, c) v_c, r = 0, 1, 2 (each product
/// v_c·entry, equal to entry·v_c).
#[inline(always)]
fn combined<D, B>(entry: impl Fn(usize, usize) -> B, v: &Vector3<D>) -> Vector3<D>
where
    D: Scalar + Mul<B, Output = D>,
{
    Vector3::from_fn(|r, _| v.x * entry(r, 0) + v.y * entry(r, 1) + v.z * entry(r, 2))
}

/// A B.
#[inline]
pub(super) fn product<D: Scalar>(a: &Matrix3<D>, b: &Matrix3<D>) -> Matrix3<D> {
    let columns = [0, 1, 2].map(|c| times(a, &b.column(c).into_owned()));
    Matrix3::from_columns(&columns)
}

/// a × b, b of dual numbers or of constants (for a constant a, a × b is
/// −(b × a), the same to the bit).
#[inline]
pub(super) fn cross<D, B>(a: &Vector3<D>, b: &Vector3<B>) -> Vector3<D>
where
    D: Scalar + Mul<B, Output = D>,
    B: nalgebra::Scalar + Copy,
{
    Vector3::new(
        a.y * b.z - a.z * b.y,
        a.z * b.x - a.x * b.z,
        a.x * b.y - a.y * b.x,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::testing::Lcg;
    use num_dual::HyperDual64;

    fn matrix(rng: &mut Lcg) -> Matrix3<HyperDual64> {
        Matrix3::from_fn(|_, _| {
            let v = rng.vector(4, -2.0, 2.0);
            HyperDual64::new(v[0], v[1], v[2], v[3])
        })
    }

    /// Each product is nalgebra's, to the bit, on hyper-dual numbers, and
    /// with a constant factor nalgebra's with that constant as one.
    #[test]
    fn the_written_out_products_are_nalgebras() {
        let mut rng = Lcg(5);
        for _ in 0..50 {
            let (a, b) = (matrix(&mut rng), matrix(&mut rng));
            let (u, v) = (b.column(0).into_owned(), b.column(1).into_owned());
            assert_eq!(times(&a, &v), a * v);
            assert_eq!(product(&a, &b), a * b);
            assert_eq!(cross(&u, &v), u.cross(&v));
            let constants = Matrix3::from_fn(|_, _| rng.uniform(-2.0, 2.0));
            let as_duals = constants.map(HyperDual64::from_re);
            let c = constants.column(0).into_owned();
            assert_eq!(times(&constants, &v), as_duals * v);
            assert_eq!(cross(&u, &c), u.cross(&c.map(HyperDual64::from_re)));
            assert_eq!(-cross(&u, &c), c.map(HyperDual64::from_re).cross(&u));
        }
    }
}
