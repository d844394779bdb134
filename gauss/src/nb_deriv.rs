//! `nb_deriv`: how many blocks `[x, dx, ddx]` an observation stacks
//! (position, + velocity, + acceleration; conventions section 1), checked here once.
use std::fmt;
use thiserror::Error;

/// A number of derivative blocks, 1, 2 or 3: built only by [`NbDeriv::new`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct NbDeriv(usize);

/// `nb_deriv` outside 1..=3; the caller names the field.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
#[error("{0} is not 1, 2 or 3")]
pub struct NbDerivError(pub usize);

impl NbDeriv {
    /// Position only.
    pub const ONE: NbDeriv = NbDeriv(1);
    /// Position and velocity.
    pub const TWO: NbDeriv = NbDeriv(2);
    /// Position, velocity and acceleration.
    pub const THREE: NbDeriv = NbDeriv(3);

    /// # Errors
    /// [`NbDerivError`] for `n` outside 1..=3.
    pub fn new(n: usize) -> Result<Self, NbDerivError> {
        if (1..=3).contains(&n) {
            Ok(NbDeriv(n))
        } else {
            Err(NbDerivError(n))
        }
    }

    /// The number of blocks, 1 to 3.
    pub fn get(self) -> usize {
        self.0
    }
}

impl TryFrom<usize> for NbDeriv {
    type Error = NbDerivError;
    fn try_from(n: usize) -> Result<Self, NbDerivError> {
        NbDeriv::new(n)
    }
}

impl From<NbDeriv> for usize {
    fn from(n: NbDeriv) -> usize {
        n.0
    }
}

impl fmt::Display for NbDeriv {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.fmt(f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_one_to_three() {
        assert_eq!(NbDeriv::new(2).unwrap().get(), 2);
        assert_eq!(NbDeriv::new(0), Err(NbDerivError(0)));
        assert_eq!(
            NbDeriv::try_from(4).unwrap_err().to_string(),
            "4 is not 1, 2 or 3"
        );
        assert_eq!(usize::from(NbDeriv::THREE), 3);
    }
}
