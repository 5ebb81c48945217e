//! Self-contained HTML reports: inline CSS and inline SVG figures, no scripts, no fonts or files from
//! the network, so that a report opens offline in any browser and can be archived as one file.

mod axes;
pub mod plot;

use std::fmt::Write as _;

use thiserror::Error;

use crate::validate::Verdict;

pub use plot::{Figure, Mark, Series, TimeAxis};

/// Errors of building a report.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ReportError {
    /// A figure could not be drawn.
    #[error("figure `{figure}` cannot be drawn: {reason}")]
    Plot {
        /// The figure's id.
        figure: String,
        /// What went wrong.
        reason: String,
    },
}

/// Result alias of this module.
pub type Result<T> = std::result::Result<T, ReportError>;

/// One piece of a section.
#[derive(Debug, Clone, PartialEq)]
pub enum Block {
    /// A paragraph of plain text (escaped).
    Text(String),
    /// A table: header cells and rows of cells (escaped).
    Table {
        /// Header cells.
        header: Vec<String>,
        /// Rows.
        rows: Vec<Vec<String>>,
    },
    /// A figure, drawn when the report is rendered.
    Figure(Figure),
    /// A verdict line: a label and its verdict, shown in [`Verdict::words`] with a style of its
    /// own (pass green, fail red, not judged grey, insufficient data amber).
    Verdict {
        /// What was checked.
        label: String,
        /// The outcome.
        verdict: Verdict,
    },
    /// A list of links to files beside the report: (text, relative path), both escaped. A path
    /// with a scheme (`http:` ...) is written as text, not as a link: a report fetches nothing.
    Links(Vec<(String, String)>),
}

/// A titled section.
#[derive(Debug, Clone, PartialEq)]
pub struct Section {
    /// Anchor id.
    pub id: String,
    /// Heading.
    pub title: String,
    /// Content.
    pub blocks: Vec<Block>,
}

impl Section {
    /// An empty section.
    pub fn new(id: &str, title: &str) -> Self {
        Self {
            id: id.to_owned(),
            title: title.to_owned(),
            blocks: vec![],
        }
    }

    /// Adds a block.
    pub fn push(&mut self, block: Block) -> &mut Self {
        self.blocks.push(block);
        self
    }
}

/// A report: a title and sections.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Report {
    /// Page title.
    pub title: String,
    /// Sections in order.
    pub sections: Vec<Section>,
}

const CSS: &str = "body{font-family:sans-serif;margin:2em auto;max-width:1060px;color:#222}\
h1{font-size:1.6em}h2{font-size:1.25em;border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}\
table{border-collapse:collapse;margin:.8em 0;font-size:.9em}td,th{border:1px solid #bbb;padding:.25em .6em;text-align:right}\
th{background:#eee}td:first-child,th:first-child{text-align:left}figure{margin:1em 0}figcaption{font-weight:bold;margin-bottom:.3em}\
.pass{color:#1a7f37;font-weight:bold}.fail{color:#c62828;font-weight:bold}\
.not-judged{color:#6e6e6e;font-weight:bold}.insufficient-data{color:#b35c00;font-weight:bold}nav a{margin-right:1em}";

/// The CSS class of a verdict (see [`CSS`]).
fn verdict_class(v: Verdict) -> &'static str {
    match v {
        Verdict::Pass => "pass",
        Verdict::Fail => "fail",
        Verdict::NotAvailable => "not-judged",
        Verdict::InsufficientData => "insufficient-data",
    }
}

/// Escapes text for HTML content and attribute values.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

impl Report {
    /// A report without sections.
    pub fn new(title: &str) -> Self {
        Self {
            title: title.to_owned(),
            sections: vec![],
        }
    }

    /// Renders the whole page, drawing every figure.
    pub fn to_html(&self) -> Result<String> {
        let mut h = String::with_capacity(1 << 20);
        let title = escape(&self.title);
        let _ = write!(
            h,
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{title}</title>\n<style>{CSS}</style>\n</head>\n<body>\n<h1>{title}</h1>\n<nav>"
        );
        for s in &self.sections {
            let _ = write!(h, "<a href=\"#{}\">{}</a>", escape(&s.id), escape(&s.title));
        }
        h.push_str("</nav>\n");
        for s in &self.sections {
            let _ = writeln!(
                h,
                "<section id=\"{}\">\n<h2>{}</h2>",
                escape(&s.id),
                escape(&s.title)
            );
            for b in &s.blocks {
                render_block(&mut h, b)?;
            }
            h.push_str("</section>\n");
        }
        h.push_str("</body>\n</html>\n");
        Ok(h)
    }
}

fn render_block(h: &mut String, block: &Block) -> Result<()> {
    match block {
        Block::Text(t) => {
            let _ = writeln!(h, "<p>{}</p>", escape(t));
        }
        Block::Table { header, rows } => {
            h.push_str("<table>\n<tr>");
            for c in header {
                let _ = write!(h, "<th>{}</th>", escape(c));
            }
            h.push_str("</tr>\n");
            for row in rows {
                h.push_str("<tr>");
                for c in row {
                    let _ = write!(h, "<td>{}</td>", escape(c));
                }
                h.push_str("</tr>\n");
            }
            h.push_str("</table>\n");
        }
        Block::Figure(f) => {
            let svg = f.to_svg()?;
            let _ = writeln!(
                h,
                "<figure id=\"{}\">\n<figcaption>{}</figcaption>\n{svg}\n</figure>",
                escape(&f.id),
                escape(&f.title)
            );
        }
        Block::Links(links) => {
            h.push_str("<ul>\n");
            for (text, path) in links {
                if path.contains(':') {
                    let _ = writeln!(h, "<li>{} ({})</li>", escape(text), escape(path));
                } else {
                    let _ = writeln!(
                        h,
                        "<li><a href=\"{}\">{}</a></li>",
                        escape(path),
                        escape(text)
                    );
                }
            }
            h.push_str("</ul>\n");
        }
        Block::Verdict { label, verdict } => {
            let _ = writeln!(
                h,
                "<p><span class=\"verdict {}\">{}</span> {}</p>",
                verdict_class(*verdict),
                verdict.words().to_uppercase(),
                escape(label)
            );
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_a_self_contained_page() {
        let mut s = Section::new("mag", "Magnetometer <raw>");
        s.push(Block::Text("a & b".into()))
            .push(Block::Table {
                header: vec!["estimate".into(), "value".into()],
                rows: vec![vec!["bias x".into(), "5800 nT".into()]],
            })
            .push(Block::Figure(
                Figure::new("fig-mag", "raw field", "time, s", "B, nT")
                    .with(Series::line("x", vec![(0.0, 1.0), (1.0, 2.0)])),
            ))
            .push(Block::Verdict {
                label: "direction residual".into(),
                verdict: Verdict::Pass,
            });
        let html = Report {
            title: "Pass".into(),
            sections: vec![s],
        }
        .to_html()
        .unwrap();
        assert!(html.starts_with("<!DOCTYPE html>"));
        assert!(html.contains("Magnetometer &lt;raw&gt;") && html.contains("a &amp; b"));
        assert!(html.contains("<figure id=\"fig-mag\">") && html.contains("<svg"));
        // the caption above its figure, not below it where it reads as the next one's title
        assert!(html.find("<figcaption>").unwrap() < html.find("<svg").unwrap());
        // Nothing that a browser would fetch: no scripts, no external sources, links or imports
        // (the SVG namespace URI is a name, not a fetch).
        for fetch in ["<script", "src=", "href=\"http", "@import", "url("] {
            assert!(!html.contains(fetch), "{fetch}");
        }
    }

    #[test]
    fn each_verdict_has_its_words_and_style() {
        let mut s = Section::new("summary", "Verdicts");
        for (k, verdict) in [
            Verdict::Pass,
            Verdict::Fail,
            Verdict::NotAvailable,
            Verdict::InsufficientData,
        ]
        .into_iter()
        .enumerate()
        {
            s.push(Block::Verdict {
                label: format!("check {k}"),
                verdict,
            });
        }
        let html = Report {
            title: "Pass".into(),
            sections: vec![s],
        }
        .to_html()
        .unwrap();
        for line in [
            "<span class=\"verdict pass\">PASS</span> check 0",
            "<span class=\"verdict fail\">FAIL</span> check 1",
            "<span class=\"verdict not-judged\">NOT JUDGED</span> check 2",
            "<span class=\"verdict insufficient-data\">INSUFFICIENT DATA</span> check 3",
        ] {
            assert!(html.contains(line), "{line} in {html}");
        }
        assert_eq!(html.matches(">PASS<").count(), 1);
        assert!(html.contains(".not-judged{") && html.contains(".insufficient-data{"));
    }
}
