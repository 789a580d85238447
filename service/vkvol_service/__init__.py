"""The vkvol HTTP render-job service. So far its store: jobs and tasks in the database
(`db`), their states and transitions (`states`), and the only ways they change (`store`:
submit with an Idempotency-Key, claim with a lease and an attempt number, heartbeat, finish,
requeue, cancel, retry). docs/service.md has the design."""
