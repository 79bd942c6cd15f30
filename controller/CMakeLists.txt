# controller: see docs/architecture.md; its process is not built yet.
