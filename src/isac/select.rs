//! The lower layer a scenario asks for (`solver { lower { form ... } }`),
//! built from its settings. The compiler refuses `span` and `full` in a
//! build without the `sdp` feature, so the fallback to the exact reduced
//! form only serves IR written by hand.

use super::LowerLayer;
#[cfg(feature = "sdp")]
use super::full::{Form, FullSdr};
use super::reduced::Reduced;
use crate::ir::{self, LowerForm};

/// A fresh lower layer with the settings `l`.
pub fn lower_layer(l: &ir::LowerLayer) -> Box<dyn LowerLayer + Send> {
    match l.form {
        #[cfg(feature = "sdp")]
        LowerForm::Full => Box::new(FullSdr::from_tolerance(Form::MinPower, l.tolerance, l.max_iterations)),
        #[cfg(feature = "sdp")]
        LowerForm::Span => {
            let mut f = FullSdr::from_tolerance(Form::MinPower, l.tolerance, l.max_iterations);
            f.span = true;
            Box::new(f)
        }
        #[cfg(not(feature = "sdp"))]
        LowerForm::Full | LowerForm::Span => Box::new(Reduced::new(l.tolerance, l.max_iterations)),
        LowerForm::Reduced => Box::new(Reduced::new(l.tolerance, l.max_iterations)),
    }
}
