"""Subcommands of ``rover-crm`` that belong to the optimization package."""
