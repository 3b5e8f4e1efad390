//! `ahc top`'s model and view, apart from the terminal and the group (issue 26 item 6): the
//! model ([`model::Model`]) is fed the monitor's `live` rows and `window` summaries and the
//! operator's keys and says what to do ([`model::Action`]); the view ([`view::draw`]) draws it
//! with ratatui. The `ahc` binary owns the terminal, the subscriptions and the control link.

pub mod model;
pub mod view;

pub use model::bank_names;
