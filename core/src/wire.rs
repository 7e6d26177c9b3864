//! Wire types shared by the server and the worker (REST request and response bodies).
