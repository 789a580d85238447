float broken() { return undefined_name; }
