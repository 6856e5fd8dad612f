"""`ground web`: the operator's station in a browser (pages, their JSON API, access, geometry)."""
