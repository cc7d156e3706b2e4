"""Stage 6: end-to-end verification of an arm (`flexarm verify`)."""
