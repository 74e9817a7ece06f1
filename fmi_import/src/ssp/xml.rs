//! A minimal element tree over quick-xml, for the SSD and SSV files (small documents read once), built in
//! time linear in the text after the bounds of [`xml_bounds::check`] (nesting depth, attributes per
//! element).
//!
//! Namespace prefixes are dropped (`ssd:Component` becomes `Component`): the SSP 1.0 element names do
//! not collide across its namespaces, and files in the wild use varying prefixes.

use quick_xml::events::{BytesStart, Event};

use xml_bounds::{Lines, line_column};

/// One XML element: local name, unescaped attributes (local names too) and child elements. Text is
/// ignored (SSD and SSV carry everything in attributes).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Node {
    /// Local element name.
    pub name: String,
    /// 1-based line of the start tag, for messages.
    pub line: usize,
    /// Attributes in document order.
    pub attrs: Vec<(String, String)>,
    /// Child elements in document order.
    pub children: Vec<Node>,
}

/// Why a document could not be read into a tree.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct XmlError {
    /// 1-based line.
    pub line: usize,
    /// 1-based column.
    pub column: usize,
    /// What the parser reported.
    pub message: String,
    /// Whether a bound of [`xml_bounds`] refused the text (else it is not well-formed).
    pub bound: bool,
}

fn local(name: &[u8]) -> String {
    let name = match name.iter().rposition(|&b| b == b':') {
        Some(p) => &name[p + 1..],
        None => name,
    };
    String::from_utf8_lossy(name).into_owned()
}

fn element(e: &BytesStart<'_>, text: &str, pos: usize, line: usize) -> Result<Node, XmlError> {
    let fail = |message: String| XmlError {
        line,
        column: line_column(text, pos).1,
        message,
        bound: false,
    };
    let mut attrs = Vec::new();
    for a in e.attributes() {
        let a = a.map_err(|err| fail(err.to_string()))?;
        let value = a.unescape_value().map_err(|err| fail(err.to_string()))?;
        let key = a.key.as_ref();
        // xmlns declarations are not data.
        if key == b"xmlns" || key.starts_with(b"xmlns:") {
            continue;
        }
        attrs.push((local(key), value.into_owned()));
    }
    Ok(Node {
        name: local(e.name().as_ref()),
        line,
        attrs,
        children: Vec::new(),
    })
}

/// The deepest level kept in the tree (the root is level 1): the deepest element the SSD reader looks at,
/// the `<ssv:Real>` of a parameter of an inline parameter set
/// (`SystemStructureDescription/System/Elements/Component/ParameterBindings/ParameterBinding/
/// ParameterValues/ParameterSet/Parameters/Parameter/Real`). Deeper elements (inside annotations, say) are
/// only counted, so that a deep document costs no more than a shallow one of the same length.
pub(crate) const TREE_DEPTH: usize = 11;

/// Parses a whole document and returns its root element, with the elements down to [`TREE_DEPTH`].
pub(crate) fn parse(text: &str) -> Result<Node, XmlError> {
    xml_bounds::check(text).map_err(|e| {
        let (line, column) = e.position();
        let bound = !matches!(e, xml_bounds::BoundError::Malformed { .. });
        XmlError {
            line,
            column,
            message: e.to_string(),
            bound,
        }
    })?;
    let mut reader = quick_xml::Reader::from_str(text);
    reader.config_mut().check_end_names = true;
    let mut stack: Vec<Node> = Vec::new();
    let mut root: Option<Node> = None;
    let mut lines = Lines::new(text);
    // Open elements below TREE_DEPTH.
    let mut skipped = 0usize;
    let err_at = |pos: u64, message: String| {
        let (line, column) = line_column(text, pos as usize);
        XmlError {
            line,
            column,
            message,
            bound: false,
        }
    };
    loop {
        let pos = reader.buffer_position();
        let event = reader
            .read_event()
            .map_err(|e| err_at(reader.error_position(), e.to_string()))?;
        let deep = stack.len() >= TREE_DEPTH;
        match event {
            Event::Start(_) if deep => skipped += 1,
            Event::Empty(_) if deep => {}
            Event::End(_) if skipped > 0 => skipped -= 1,
            Event::Start(e) => {
                let line = lines.line_at(pos as usize);
                stack.push(element(&e, text, pos as usize, line)?);
            }
            Event::Empty(e) => {
                let line = lines.line_at(pos as usize);
                let node = element(&e, text, pos as usize, line)?;
                match stack.last_mut() {
                    Some(parent) => parent.children.push(node),
                    None if root.is_none() => root = Some(node),
                    None => return Err(err_at(pos, "a second root element".into())),
                }
            }
            Event::End(_) => {
                let node = stack
                    .pop()
                    .ok_or_else(|| err_at(pos, "an end tag without a start tag".into()))?;
                match stack.last_mut() {
                    Some(parent) => parent.children.push(node),
                    None if root.is_none() => root = Some(node),
                    None => return Err(err_at(pos, "a second root element".into())),
                }
            }
            Event::Eof => break,
            _ => {}
        }
    }
    if let Some(open) = stack.last() {
        return Err(XmlError {
            line: open.line,
            column: 1,
            message: format!("<{}> is never closed (the file is truncated?)", open.name),
            bound: false,
        });
    }
    root.ok_or_else(|| err_at(0, "the document has no root element".into()))
}

impl Node {
    /// The value of an attribute.
    pub fn attr(&self, key: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    /// Child elements with this local name.
    pub fn children_named<'a>(&'a self, name: &'a str) -> impl Iterator<Item = &'a Node> + 'a {
        self.children.iter().filter(move |c| c.name == name)
    }

    /// The first child element with this local name.
    pub fn child(&self, name: &str) -> Option<&Node> {
        self.children.iter().find(|c| c.name == name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_prefixed_elements_and_attributes() {
        let n = parse(
            r#"<?xml version="1.0"?><ssd:A xmlns:ssd="u" x="1"><ssd:B y="&lt;2"/><C></C></ssd:A>"#,
        )
        .unwrap();
        assert_eq!(n.name, "A");
        assert_eq!(n.attrs, vec![("x".to_string(), "1".to_string())]);
        assert_eq!(n.children.len(), 2);
        assert_eq!(n.child("B").unwrap().attr("y"), Some("<2"));
        assert_eq!(n.children[1].name, "C");
    }

    #[test]
    fn reports_position_of_mismatched_end_tags() {
        let e = parse("<a>\n<b>\n</c></a>").unwrap_err();
        assert_eq!(e.line, 3, "{e:?}");
        let e = parse("<a><b/>").unwrap_err();
        assert!(e.message.contains("never closed"), "{e:?}");
    }
}
