"""The service layer: keyword-only functions between the routes and the
store, the dispatcher and the core.  Routes never touch the database."""
