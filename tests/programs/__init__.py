"""How the programs start: the compiled modules, OpenSSL left out of the daemons."""
