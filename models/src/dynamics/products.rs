//! The 3 × 3 and 3-vector products of the dynamics, written out.
//!
//! nalgebra's generic products suit any scalar, but for a dual number they
//! are not inlined and its matrix–vector product computes 1·a·x + 1·y
//! for every entry: multiplications by one that cost a full product of
//! dual numbers each. Written out, one product and one sum per term; the
//! terms are taken in nalgebra's order, so an `f64` result is the same.

use nalgebra::{Matrix3, Vector3};

use super::Scalar;

/// A v.
#[inline]
pub(super) fn times<D: Scalar>(a: &Matrix3<D>, v: &Vector3<D>) -> Vector3<D> {
    combined(|r, c| a[(r, c)], v)
}

/// Aᵀ v.
#[inline]
pub(super) fn transpose_times<D: Scalar>(a: &Matrix3<D>, v: &Vector3<D>) -> Vector3<D> {
    combined(|r, c| a[(c, r)], v)
}

/// The vector of rows Σ_c entry(r, c) v_c, r = 0, 1, 2.
#[inline(always)]
fn combined<D: Scalar>(entry: impl Fn(usize, usize) -> D, v: &Vector3<D>) -> Vector3<D> {
    Vector3::from_fn(|r, _| entry(r, 0) * v.x + entry(r, 1) * v.y + entry(r, 2) * v.z)
}

/// A B.
#[inline]
pub(super) fn product<D: Scalar>(a: &Matrix3<D>, b: &Matrix3<D>) -> Matrix3<D> {
    let columns = [0, 1, 2].map(|c| times(a, &b.column(c).into_owned()));
    Matrix3::from_columns(&columns)
}

/// a × b.
#[inline]
pub(super) fn cross<D: Scalar>(a: &Vector3<D>, b: &Vector3<D>) -> Vector3<D> {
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

    /// Each product is nalgebra's, to the bit, on hyper-dual numbers.
    #[test]
    fn the_written_out_products_are_nalgebras() {
        let mut rng = Lcg(5);
        for _ in 0..50 {
            let (a, b) = (matrix(&mut rng), matrix(&mut rng));
            let (u, v) = (b.column(0).into_owned(), b.column(1).into_owned());
            assert_eq!(times(&a, &v), a * v);
            assert_eq!(transpose_times(&a, &v), a.tr_mul(&v));
            assert_eq!(product(&a, &b), a * b);
            assert_eq!(cross(&u, &v), u.cross(&v));
        }
    }
}
