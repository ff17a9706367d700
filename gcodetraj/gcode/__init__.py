"""Front end: text -> blocks (parse) -> segments (interpret)."""
