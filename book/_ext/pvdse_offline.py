"""Sphinx extension of the pvdse book: keep the pages self-contained and clean offline.

- sphinx-thebe (added by Jupyter Book whatever the config) registers its configuration
  script twice, which is a JavaScript error ("THEBE_JS_URL has already been declared"),
  and points at a remote bundle; the book has no live code cells, so its scripts go.
- Scripts registered twice (the toggle-button selector) are kept once.
- MathJax is loaded on every page, not only on pages with equations: chapter titles
  with math (e.g. the sparsity chapter's gamma) appear in every page's navigation.
"""


def _clean_scripts(app, pagename, templatename, context, doctree):
    files = context.get("script_files")
    if not files:
        return
    seen, kept = set(), []
    for js in files:
        name = str(getattr(js, "filename", js) or "")
        body = str(getattr(js, "attributes", {}).get("body", "") or "")
        if name.endswith("sphinx-thebe.js") or "THEBE_JS_URL" in body:
            continue
        key = (name, body)
        if key in seen:
            continue
        seen.add(key)
        kept.append(js)
    files[:] = kept


def setup(app):
    app.set_html_assets_policy("always")
    app.connect("html-page-context", _clean_scripts, priority=900)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
