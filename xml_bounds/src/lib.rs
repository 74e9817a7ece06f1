//! `xml_bounds`: the bounds every XML reader of gaitfmu applies before a parser sees the text, and the
//! line/column positions its messages give.
//!
//! [`check`] reads the text once with quick-xml, in time linear in its length and memory linear in the
//! nesting depth, and refuses
//!
//! - elements nested deeper than [`MAX_DEPTH`] (256) levels: the default limit of libxml2, so lxml and fmpy
//!   refuse such files too. Real files nest far less: a `modelDescription.xml` 4 levels
//!   (`fmiModelDescription/ModelVariables/ScalarVariable/Real`) plus what a tool puts in its
//!   `VendorAnnotations`, an `.ssd` 11 (`.../Component/ParameterBindings/.../Parameter/Real`) plus 2 per
//!   nested system, an `.ssv` 5, a URDF 5 (`robot/link/visual/geometry/mesh`). Deep nesting is what makes
//!   recursive parsers overflow their stack (urdf-rs walks its element tree recursively) and made our own
//!   readers quadratic;
//! - elements with more than [`MAX_ATTRIBUTES`] (256) attributes: quick-xml's duplicate-attribute check is
//!   quadratic in their number (one element with 100,000 attributes, 1.5 MB, took 57 s, 10,000 took
//!   0.46 s), and the largest element of these formats (`<CoSimulation>`) has 12;
//! - text that is not well-formed XML, at the first error (so that a parser that is laxer than quick-xml
//!   cannot be led past the checks).
//!
//! The readers of `modelDescription.xml`, `.ssd`, `.ssv` (the `fmi_import` crate) and URDF (the `plant`
//! crate) call it first and report its errors as their own.

/// The deepest nesting of elements accepted (the root element is level 1).
pub const MAX_DEPTH: usize = 256;

/// The most attributes one element may have.
pub const MAX_ATTRIBUTES: usize = 256;

/// Why [`check`] refused a text. The position is that of the element concerned (or where the parser
/// stopped); [`std::fmt::Display`] gives the problem and what to do, without the position, which callers
/// put in their own words.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum BoundError {
    /// An element is nested deeper than [`MAX_DEPTH`].
    #[error(
        "elements nest more than {limit} levels deep, the limit of this reader and of libxml2 (lxml, fmpy); FMI, SSP and URDF files nest about 10 levels, so this one is broken or made to stall its reader"
    )]
    TooDeep {
        /// 1-based line of the element that goes past the limit.
        line: usize,
        /// 1-based column.
        column: usize,
        /// [`MAX_DEPTH`].
        limit: usize,
    },
    /// An element has more than [`MAX_ATTRIBUTES`] attributes.
    #[error(
        "<{element}> has more than {limit} attributes, the limit of this reader; elements of FMI, SSP and URDF files have at most about 12, so this one is broken or made to stall its reader"
    )]
    TooManyAttributes {
        /// 1-based line of the element.
        line: usize,
        /// 1-based column.
        column: usize,
        /// Its name as written.
        element: String,
        /// [`MAX_ATTRIBUTES`].
        limit: usize,
    },
    /// The text is not well-formed XML.
    #[error("{message}")]
    Malformed {
        /// 1-based line where the parser stopped.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What quick-xml reported.
        message: String,
    },
}

impl BoundError {
    /// 1-based (line, column) of the problem.
    pub fn position(&self) -> (usize, usize) {
        match self {
            BoundError::TooDeep { line, column, .. }
            | BoundError::TooManyAttributes { line, column, .. }
            | BoundError::Malformed { line, column, .. } => (*line, *column),
        }
    }
}

/// Checks `text` against [`MAX_DEPTH`] and [`MAX_ATTRIBUTES`], and that it is well-formed, in one pass
/// linear in its length.
pub fn check(text: &str) -> Result<(), BoundError> {
    check_with(text, MAX_DEPTH, MAX_ATTRIBUTES)
}

/// [`check`] with other limits (for tests and for readers that need a tighter bound).
pub fn check_with(text: &str, max_depth: usize, max_attributes: usize) -> Result<(), BoundError> {
    use quick_xml::events::Event;
    let mut reader = quick_xml::Reader::from_str(text);
    reader.config_mut().check_end_names = true;
    let mut depth = 0usize;
    loop {
        let pos = reader.buffer_position() as usize;
        let event = reader.read_event().map_err(|e| {
            let (line, column) = line_column(text, reader.error_position() as usize);
            BoundError::Malformed {
                line,
                column,
                message: e.to_string(),
            }
        })?;
        let (start, opens) = match &event {
            Event::Start(e) => (e, true),
            Event::Empty(e) => (e, false),
            Event::End(_) => {
                depth = depth.saturating_sub(1);
                continue;
            }
            Event::Eof => return Ok(()),
            _ => continue,
        };
        if depth + 1 > max_depth {
            let (line, column) = line_column(text, pos);
            return Err(BoundError::TooDeep {
                line,
                column,
                limit: max_depth,
            });
        }
        // Counting without quick-xml's duplicate check keeps this linear; the reader's own parse checks
        // duplicates among the (few) attributes left.
        if start.attributes().with_checks(false).count() > max_attributes {
            let (line, column) = line_column(text, pos);
            return Err(BoundError::TooManyAttributes {
                line,
                column,
                element: String::from_utf8_lossy(start.name().as_ref()).into_owned(),
                limit: max_attributes,
            });
        }
        if opens {
            depth += 1;
        }
    }
}

/// 1-based (line, column) of a byte offset (columns count bytes). Linear in `offset`: for the positions of
/// many elements of one text use [`Lines`].
pub fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text.as_bytes()[..offset];
    let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
    let line_start = before
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(0, |p| p + 1);
    (line, offset - line_start + 1)
}

/// Line numbers of increasing byte offsets of one text, each newline counted once: linear in the text's
/// length over all calls, where [`line_column`] for every element of a document would be quadratic.
#[derive(Debug, Clone)]
pub struct Lines<'a> {
    text: &'a [u8],
    offset: usize,
    line: usize,
}

impl<'a> Lines<'a> {
    /// A counter at the start of `text`.
    pub fn new(text: &'a str) -> Self {
        Lines {
            text: text.as_bytes(),
            offset: 0,
            line: 1,
        }
    }

    /// The 1-based line of byte `offset` (clamped to the text). An offset before the previous one counts
    /// again from the start.
    pub fn line_at(&mut self, offset: usize) -> usize {
        let offset = offset.min(self.text.len());
        if offset < self.offset {
            self.offset = 0;
            self.line = 1;
        }
        self.line += self.text[self.offset..offset]
            .iter()
            .filter(|&&b| b == b'\n')
            .count();
        self.offset = offset;
        self.line
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn nested(depth: usize) -> String {
        "<a>".repeat(depth) + &"</a>".repeat(depth)
    }

    #[test]
    fn depth_up_to_the_limit_is_accepted_one_more_is_refused_where_it_starts() {
        assert_eq!(check(&nested(MAX_DEPTH)), Ok(()));
        // An empty element at the limit's depth is one level deeper too.
        let inner = format!(
            "{}<b/>{}",
            "<a>".repeat(MAX_DEPTH),
            "</a>".repeat(MAX_DEPTH)
        );
        assert!(matches!(check(&inner), Err(BoundError::TooDeep { .. })));
        let text = format!("<r>\n  {}", nested(MAX_DEPTH));
        match check(&text) {
            Err(e @ BoundError::TooDeep { .. }) => {
                // The 257th element starts on line 2 after the 255 `<a>` before it.
                assert_eq!(e.position(), (2, 3 + 3 * (MAX_DEPTH - 1)));
                assert!(e.to_string().contains("256 levels"), "{e}");
            }
            other => panic!("expected TooDeep, got {other:?}"),
        }
        // Siblings do not add up: many shallow elements are fine.
        assert_eq!(check(&format!("<r>{}</r>", "<a/>".repeat(10_000))), Ok(()));
    }

    #[test]
    fn attributes_are_counted_per_element() {
        let attrs = |n: usize| (0..n).map(|i| format!(" a{i}=\"{i}\"")).collect::<String>();
        assert_eq!(check(&format!("<r{}/>", attrs(MAX_ATTRIBUTES))), Ok(()));
        let e = check(&format!(
            "<r>\n<big{}></big></r>",
            attrs(MAX_ATTRIBUTES + 1)
        ))
        .unwrap_err();
        assert!(
            matches!(&e, BoundError::TooManyAttributes { element, line: 2, column: 1, .. } if element == "big"),
            "{e:?}"
        );
    }

    #[test]
    fn malformed_text_is_refused_at_its_position() {
        let e = check("<a>\n<b>\n</c></a>").unwrap_err();
        assert!(matches!(e, BoundError::Malformed { line: 3, .. }), "{e:?}");
        // An unclosed element is not reported here (the reader says which one); an end tag without start is.
        assert_eq!(check("<a><b>"), Ok(()));
        assert!(check("</a>").is_err());
    }

    #[test]
    fn lines_count_each_newline_once_and_agree_with_line_column() {
        let text = "a\nbb\n\nccc\nd";
        let mut lines = Lines::new(text);
        for offset in 0..=text.len() + 2 {
            assert_eq!(
                lines.line_at(offset),
                line_column(text, offset).0,
                "{offset}"
            );
        }
        assert_eq!(lines.line_at(0), 1, "going back restarts");
        assert_eq!(line_column("ab\ncd", 4), (2, 2));
        assert_eq!(line_column("ab", 0), (1, 1));
    }
}
