//! `eft-report`: what a run, a sweep or a sizing looks like to a reader. Figures as SVG and
//! PNG drawn with the embedded DejaVu Sans ([`figures`], the paper's figures in
//! [`figures::paper`]) and one self-contained HTML page per report ([`html`]: inline SVG,
//! no script, no external reference). The CLI's `eft report` and `--plot` flags call it.
#![deny(missing_docs)]

pub mod figures;
pub mod html;
