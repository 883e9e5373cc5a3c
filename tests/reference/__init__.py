"""An independent reference implementation of Prestero's REMUS 100 model (scipy ODE), for tests."""
