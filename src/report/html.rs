//! Self-contained HTML pages: inline style, no script, images beside the page by relative path,
//! nothing fetched from the network. [`markdown_page`] turns a Markdown report (its tables
//! included) into a page with its plots.

use std::fmt::Write as _;
use std::path::Path;

/// Escapes text for HTML content and attribute values.
pub fn esc(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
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

const STYLE: &str = "body{font-family:'DejaVu Sans',Verdana,sans-serif;margin:24px auto;\
max-width:1240px;color:#222;line-height:1.4}h1{font-size:26px}h2{font-size:20px;\
border-bottom:1px solid #ccc;padding-bottom:4px;margin-top:32px}table{border-collapse:collapse;\
margin:8px 0 16px}td,th{border:1px solid #bbb;padding:3px 8px;text-align:left;font-size:14px}\
th{background:#eee}td.num{text-align:right;font-variant-numeric:tabular-nums}\
figure{margin:12px 0 20px}figure img{max-width:100%;border:1px solid #ddd}\
figcaption{font-size:14px;color:#444}.frames{display:grid;grid-template-columns:1fr 1fr;\
gap:12px}.frames img{width:100%}.anim img{width:640px}code{background:#f3f3f3;padding:1px 4px}\
pre{background:#f3f3f3;padding:8px;overflow-x:auto}";

/// A whole page around `body` (already HTML).
pub fn page(title: &str, body: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; img-src 'self' file:; style-src 'unsafe-inline'\">\n\
         <title>{}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n{body}</body>\n</html>\n",
        esc(title)
    )
}

/// A table: header cells, then rows; cells are text (escaped). Cells that parse as numbers are
/// right-aligned.
pub fn table(header: &[&str], rows: &[Vec<String>]) -> String {
    let mut s = String::from("<table>\n<tr>");
    for h in header {
        let _ = write!(s, "<th>{}</th>", esc(h));
    }
    s.push_str("</tr>\n");
    for r in rows {
        s.push_str("<tr>");
        for c in r {
            let num = c.trim().parse::<f64>().is_ok();
            let _ = write!(
                s,
                "<td{}>{}</td>",
                if num { " class=\"num\"" } else { "" },
                esc(c)
            );
        }
        s.push_str("</tr>\n");
    }
    s.push_str("</table>\n");
    s
}

/// A table of text: like [`table`], every cell left-aligned.
pub fn text_table(header: &[&str], rows: &[Vec<String>]) -> String {
    table(header, rows).replace(" class=\"num\"", "")
}

/// An image with a caption, and a link to its SVG when `svg` is given (relative paths).
pub fn figure(src: &str, alt: &str, caption: &str, svg: Option<&str>) -> String {
    let link = svg.map_or(String::new(), |v| {
        format!(" (<a href=\"{}\">SVG</a>)", esc(v))
    });
    format!(
        "<figure><img src=\"{}\" alt=\"{}\"><figcaption>{}{link}</figcaption></figure>\n",
        esc(src),
        esc(alt),
        esc(caption)
    )
}

/// A Markdown report as a page, followed by its plots (`(png, caption, svg)`, relative paths).
pub fn markdown_page(title: &str, markdown: &str, plots: &[(&str, &str, Option<&str>)]) -> String {
    use pulldown_cmark::{Options, Parser, html};
    let mut body = String::new();
    html::push_html(&mut body, Parser::new_ext(markdown, Options::ENABLE_TABLES));
    if !plots.is_empty() {
        // Under the report's own "Plots" section when it has one.
        if !markdown.contains("\n## Plots") {
            body.push_str("<h2 id=\"plots\">Plots</h2>\n");
        }
        for (png, caption, svg) in plots {
            body.push_str(&figure(png, caption, caption, *svg));
        }
    }
    page(title, &body)
}

/// Every `src="..."` and `href="..."` value of a page.
pub fn links(html: &str) -> Vec<String> {
    let mut out = Vec::new();
    for key in ["src=\"", "href=\""] {
        let mut rest = html;
        while let Some(i) = rest.find(key) {
            rest = &rest[i + key.len()..];
            if let Some(j) = rest.find('"') {
                out.push(rest[..j].replace("&amp;", "&"));
                rest = &rest[j..];
            }
        }
    }
    out
}

/// The links of a page that are not relative paths to existing files under `dir` (remote
/// addresses, absolute paths and missing files), for checks.
pub fn broken_links(html: &str, dir: &Path) -> Vec<String> {
    links(html)
        .into_iter()
        .filter(|l| {
            l.contains(':') || l.starts_with('/') || l.contains("..") || !dir.join(l).is_file()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn markdown_tables_become_html_tables_and_links_are_checked() {
        let md = "# Study\n\n| a | b |\n|---|---|\n| 1 | x<y |\n";
        let html = markdown_page("t", md, &[("p.png", "a plot", Some("p.svg"))]);
        assert!(html.contains("<table>"), "{html}");
        assert!(html.contains("<td>x&lt;y</td>"), "{html}");
        let dir = tempfile::tempdir().unwrap();
        assert_eq!(broken_links(&html, dir.path()), vec!["p.png", "p.svg"]);
        std::fs::write(dir.path().join("p.png"), b"x").unwrap();
        std::fs::write(dir.path().join("p.svg"), b"x").unwrap();
        assert!(broken_links(&html, dir.path()).is_empty());
        let remote = "<img src=\"https://example.org/a.png\">";
        assert_eq!(broken_links(remote, dir.path()).len(), 1);
    }

    #[test]
    fn text_is_escaped() {
        assert_eq!(esc("a<b & \"c\""), "a&lt;b &amp; &quot;c&quot;");
        let t = table(&["x"], &[vec!["1.5".into()], vec!["<n/a>".into()]]);
        assert!(t.contains("<td class=\"num\">1.5</td>"));
        assert!(t.contains("<td>&lt;n/a&gt;</td>"));
    }
}
