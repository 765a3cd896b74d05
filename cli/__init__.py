"""cappa's command line."""
