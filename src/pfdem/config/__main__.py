"""``python -m pfdem.config > docs/config.md`` prints the configuration reference."""

from pfdem.config.reference import reference_markdown

print(reference_markdown())
