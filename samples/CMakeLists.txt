# samples: built-in sample data.
