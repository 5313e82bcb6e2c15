"""Files a user gives (YAML read with limits) and keeps (results, recordings: written whole or not at all)."""
