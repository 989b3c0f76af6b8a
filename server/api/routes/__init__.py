"""One module per resource; each handler is a thin call into the service."""
