"""The vkvol HTTP render-job service: jobs and tasks in the database (`db`, its migrations in
`migrations`), their states and transitions (`states`), the only ways they change (`store`),
`run_task` (`tasks`), the workers (`worker`) and what carries task ids to them (`queue`), the
artifacts by content (`artifacts`, a job's own in `jobfiles`), the HTTP API (`api`, its live
routes and page in `live` and `web`) and the settings. docs/service.md has the design."""
