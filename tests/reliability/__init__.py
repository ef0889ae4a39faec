"""The reliability suite: bad inputs, faults and signals across every command and the API."""
