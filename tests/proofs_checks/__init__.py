"""Tests of the certifier's claims (``proofs_checks/``) and of the certificate."""
