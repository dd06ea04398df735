"""What a run keeps: the fsynced episode journal (`journal`), MLflow (`tracking`, through
the `outbox` when the server is down), progress a log can show (`progress`), episode
videos replayed from their seeds (`video`) and the demonstrations dataset (`demos`)."""
