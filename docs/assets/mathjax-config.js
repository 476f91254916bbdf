// MathJax 3 for the formulas pymdownx.arithmatex marks (class "arithmatex", \( \) and \[ \]);
// the script itself is served from assets/mathjax/ (scripts/docs/mkdocs_hooks.py).
window.MathJax = {
  tex: {
    inlineMath: [["\\(", "\\)"]],
    displayMath: [["\\[", "\\]"]],
    processEscapes: true,
    processEnvironments: true,
  },
  options: {
    ignoreHtmlClass: ".*|",
    processHtmlClass: "arithmatex",
  },
};
