"""Drop repeated script tags from the pages.

Jupyter Book 1 reads the sources in two passes and some extensions
(sphinx-thebe, sphinx-togglebutton) add their inline scripts on each — once
with the file name ``None``, once with ``""`` — so every page declared
``const THEBE_JS_URL`` twice: a console error in every browser.
"""


def _key(script):
    attributes = tuple(sorted(getattr(script, "attributes", {}).items()))
    return (getattr(script, "filename", None) or "", getattr(script, "priority", 0), attributes)


def _dedupe(app, pagename, templatename, context, doctree):
    seen, unique = set(), []
    for script in context.get("script_files", []):
        key = _key(script)
        if key not in seen:
            seen.add(key)
            unique.append(script)
    context["script_files"] = unique


def setup(app):
    app.connect("html-page-context", _dedupe)
    return {"version": "1.0", "parallel_read_safe": True, "parallel_write_safe": True}
