"""Result files: the store (atomic, locked, provenance), the layout of every tree, lobe-table
queries and export."""
