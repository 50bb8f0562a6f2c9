"""Design-space exploration: samples of the design variables, each analysed and checked,
stored as they finish in a resumable SQLite file."""
