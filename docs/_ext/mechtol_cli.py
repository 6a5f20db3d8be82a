"""A Sphinx directive that prints the ``mechtol`` command's own help, so the CLI page never lags.

``.. mechtol-help::`` prints ``mechtol --help``; ``.. mechtol-help:: analyze`` the subcommand's.
"""

from docutils import nodes
from sphinx.util.docutils import SphinxDirective


class MechtolHelp(SphinxDirective):
    optional_arguments = 1
    has_content = False

    def run(self):
        from mechtol.cli import _parser

        parser = _parser()
        if self.arguments:
            sub = next(a for a in parser._actions if a.dest == "command")
            name = self.arguments[0]
            if name not in sub.choices:
                raise self.error(f"mechtol has no command {name!r}")
            parser = sub.choices[name]
        text = parser.format_help()
        block = nodes.literal_block(text, text)
        block["language"] = "text"
        return [block]


def setup(app):
    app.add_directive("mechtol-help", MechtolHelp)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
