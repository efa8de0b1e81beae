//! How roadmu reads its CSV files (est.csv, segments.csv, truth.csv): the `csv` crate with
//! every cell trimmed, blank lines skipped, records of any length let through (each reader
//! checks the count against its header and says what it expected), and errors that carry the
//! 1-based line of the record.
//!
//! The line is csv's [`csv::Position`] moved past what the reader skipped: csv reports a
//! record at the position where it started looking for it, so after blank or comment lines
//! (rust-csv issue 208), and after every CRLF (the position is then the `\n`), its line is
//! that of the skipped text. [`Records`] reads text in memory and scans from there to the
//! record's first byte.

/// The records of a CSV text, with their lines.
#[derive(Debug)]
pub struct Records<'t> {
    text: &'t [u8],
    rd: csv::Reader<&'t [u8]>,
    comments: bool,
}

/// Text the `csv` crate could not read as records: the line and what went wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct Error {
    /// 1-based line.
    pub line: u64,
    /// What was wrong.
    pub message: String,
}

impl<'t> Records<'t> {
    /// Headerless records of `text` (a caller reads its header as the first record).
    /// `comments`: lines starting with `#` are skipped (truth.csv allows them).
    pub fn new(text: &'t str, comments: bool) -> Self {
        let rd = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .trim(csv::Trim::All)
            .comment(comments.then_some(b'#'))
            .from_reader(text.as_bytes());
        Self { text: text.as_bytes(), rd, comments }
    }

    /// The next record that is not blank into `rec`, and its 1-based line; `None` at the end.
    pub fn next(&mut self, rec: &mut csv::StringRecord) -> Result<Option<u64>, Error> {
        loop {
            match self.rd.read_record(rec) {
                Ok(false) => return Ok(None),
                // A line of spaces is one empty cell once trimmed.
                Ok(true) if rec.len() == 1 && rec[0].is_empty() => continue,
                Ok(true) => return Ok(Some(rec.position().map_or(0, |p| self.line_at(p)))),
                // Text in memory is UTF-8 and cannot fail to read; kept as an error anyway.
                Err(e) => {
                    let line = self.line_at(e.position().unwrap_or(self.rd.position()));
                    return Err(Error { line, message: e.to_string() });
                }
            }
        }
    }

    /// The line of the first byte at or after `p` that is not a line break or in a comment
    /// line: where the record csv found from `p` starts.
    fn line_at(&self, p: &csv::Position) -> u64 {
        let (mut line, mut i) = (p.line(), usize::try_from(p.byte()).unwrap_or(usize::MAX));
        while let Some(&b) = self.text.get(i) {
            match b {
                b'\n' => line += 1,
                b'\r' if self.text.get(i + 1) == Some(&b'\n') => {}
                b'\r' => line += 1,
                b'#' if self.comments => {
                    match self.text[i..].iter().position(|&c| c == b'\n') {
                        Some(n) => i += n,
                        None => return line,
                    }
                    continue;
                }
                _ => return line,
            }
            i += 1;
        }
        line
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lines(text: &str, comments: bool) -> Vec<(u64, String)> {
        let mut r = Records::new(text, comments);
        let mut rec = csv::StringRecord::new();
        let mut out = Vec::new();
        while let Some(line) = r.next(&mut rec).unwrap() {
            out.push((line, rec[0].to_string()));
        }
        out
    }

    fn at(v: &[(u64, &str)]) -> Vec<(u64, String)> {
        v.iter().map(|(l, s)| (*l, s.to_string())).collect()
    }

    #[test]
    fn lines_count_blank_and_comment_lines_and_crlf() {
        let want = at(&[(1, "1"), (3, "3"), (4, "4")]);
        assert_eq!(lines("1\n\n3\n4\n", false), want);
        assert_eq!(lines("1\r\n\r\n3\r\n4\r\n", false), want);
        assert_eq!(lines("1\n   \n3\n4", false), want);
        assert_eq!(lines("1\n#c\n3\n4\n", true), want);
        assert_eq!(lines("1\r\n# c\r\n3\r\n4", true), want);
        assert_eq!(lines("\n\n3\n4\n", false), at(&[(3, "3"), (4, "4")]));
        assert_eq!(lines("1\n\"a\nb\"\n\n5\n", false), at(&[(1, "1"), (2, "a\nb"), (5, "5")]));
        // Without comments a `#` line is a record.
        assert_eq!(lines("a, b\n# x\n", false), at(&[(1, "a"), (2, "# x")]));
    }
}
