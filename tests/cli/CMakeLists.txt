# CLI tests (added with cli/)
