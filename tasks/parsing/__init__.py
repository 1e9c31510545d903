"""Goal parsing: ``(text, scene state, optional image) -> GoalSet`` with pluggable backends."""

from .base import (
           DEFAULT_PARSER,
           GoalParser,
           available_parsers,
           get_parser,
           load_parser_plugins,
           parse_command,
           register_parser,
           validate_goals,
)

__all__ = ["DEFAULT_PARSER", "GoalParser", "available_parsers", "get_parser", "load_parser_plugins", "parse_command",
           "register_parser", "validate_goals"]
