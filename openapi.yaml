openapi: 3.0.3
info:
  title: Delineate
  description: Road networks from orthophotos and elevation models, and certified stereo correspondences,
    as OGC API – Processes.
  version: see /health
paths:
  /:
    get:
      tags:
      - Capabilities
      summary: Landing page
      description: 'The entry point: links to the API definition, conformance, processes and jobs.'
      operationId: landing__get
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/LandingPage'
        '500':
          description: Server error
          content:
            application/problem+json:
              schema:
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
                type: object
                required:
                - type
                - title
                - status
                - detail
        '404':
          description: Not found
          content:
            application/problem+json:
              schema:
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
                type: object
                required:
                - type
                - title
                - status
                - detail
  /conformance:
    get:
      tags:
      - Capabilities
      summary: Conformance classes
      description: The OGC API – Processes conformance classes this service implements.
      operationId: conformance_conformance_get
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Conformance'
        '500':
          description: Server error
          content:
            application/problem+json:
              schema:
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
                type: object
                required:
                - type
                - title
                - status
                - detail
  /problems/{name}:
    get:
      tags:
      - Capabilities
      summary: A problem type
      description: What a problem ``type`` of this service (``…/problems/NAME``) means, and its usual
        status.
      operationId: problem_type_problems__name__get
      parameters:
      - name: name
        in: path
        required: true
        schema:
          type: string
          maxLength: 64
          title: Name
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProblemType'
        '500':
          description: Server error
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '404':
          description: Not found
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '422':
          description: Validation Error
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HTTPValidationError'
  /health:
    get:
      tags:
      - Capabilities
      summary: Liveness probe
      description: Up, and which version.
      operationId: health_health_get
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                additionalProperties:
                  type: string
                type: object
                title: Response Health Health Get
        '500':
          description: Server error
          content:
            application/problem+json:
              schema:
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
                type: object
                required:
                - type
                - title
                - status
                - detail
  /processes:
    get:
      tags:
      - Processes
      summary: The processes
      description: Every process this service runs.
      operationId: list_processes_processes_get
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProcessList'
        '500':
          description: Server error
          content:
            application/problem+json:
              schema:
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
                type: object
                required:
                - type
                - title
                - status
                - detail
  /processes/{processID}:
    get:
      tags:
      - Processes
      summary: A process's description
      description: The inputs (with their bounds) and outputs of a process.
      operationId: describe_process_processes__processID__get
      parameters:
      - name: processID
        in: path
        required: true
        schema:
          type: string
          title: Processid
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProcessDescription'
        '500':
          description: Server error
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '404':
          description: Not found
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '422':
          description: Validation Error
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HTTPValidationError'
  /processes/road-extraction/execution:
    post:
      tags:
      - Processes
      - Processes
      summary: Execute road-extraction
      description: 'Run road extraction: synchronously (small inputs) or, with `Prefer: respond-async`,
        as a job (201 and Location).'
      operationId: execute_road_extraction
      security:
      - APIKeyHeader: []
      parameters:
      - name: prefer
        in: header
        required: false
        schema:
          anyOf:
          - type: string
            maxLength: 1000
          - nullable: true
          description: '`respond-async` for an asynchronous job'
          title: Prefer
        description: '`respond-async` for an asynchronous job'
      - name: Idempotency-Key
        in: header
        required: false
        schema:
          anyOf:
          - type: string
            minLength: 1
            maxLength: 200
          - nullable: true
          description: Resubmitting with the same key returns the same job
          title: Idempotency-Key
        description: Resubmitting with the same key returns the same job
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/Execute_RoadExtractionInputs_'
      responses:
        '200':
          description: The results (a document, or with response 'raw' the output itself)
          content:
            application/json:
              schema:
                type: object
            application/geo+json:
              schema:
                type: object
            image/png:
              schema:
                type: string
                format: binary
            image/tiff; application=geotiff:
              schema:
                type: string
                format: binary
        '500':
          description: Server error
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '201':
          description: 'Accepted: the job runs asynchronously'
          headers:
            Location:
              description: the job's URL
              schema:
                type: string
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/StatusInfo'
        '400':
          description: Bad request
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '401':
          description: No or unknown API key
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '403':
          description: Input refused
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '404':
          description: Not found
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '409':
          description: Conflict
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '413':
          description: Too large
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '422':
          description: Unprocessable input
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '429':
          description: Too many jobs queued
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
  /processes/stereo-matching/execution:
    post:
      tags:
      - Processes
      - Processes
      summary: Execute stereo-matching
      description: 'Run stereo matching: synchronously (small inputs) or, with `Prefer: respond-async`,
        as a job (201 and Location).'
      operationId: execute_stereo_matching
      security:
      - APIKeyHeader: []
      parameters:
      - name: prefer
        in: header
        required: false
        schema:
          anyOf:
          - type: string
            maxLength: 1000
          - nullable: true
          description: '`respond-async` for an asynchronous job'
          title: Prefer
        description: '`respond-async` for an asynchronous job'
      - name: Idempotency-Key
        in: header
        required: false
        schema:
          anyOf:
          - type: string
            minLength: 1
            maxLength: 200
          - nullable: true
          description: Resubmitting with the same key returns the same job
          title: Idempotency-Key
        description: Resubmitting with the same key returns the same job
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/Execute_StereoMatchingInputs_'
      responses:
        '200':
          description: The results (a document, or with response 'raw' the output itself)
          content:
            application/json:
              schema:
                type: object
            application/geo+json:
              schema:
                type: object
            image/png:
              schema:
                type: string
                format: binary
            image/tiff; application=geotiff:
              schema:
                type: string
                format: binary
        '500':
          description: Server error
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '201':
          description: 'Accepted: the job runs asynchronously'
          headers:
            Location:
              description: the job's URL
              schema:
                type: string
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/StatusInfo'
        '400':
          description: Bad request
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '401':
          description: No or unknown API key
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '403':
          description: Input refused
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '404':
          description: Not found
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '409':
          description: Conflict
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '413':
          description: Too large
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '422':
          description: Unprocessable input
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '429':
          description: Too many jobs queued
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
  /processes/evaluation/execution:
    post:
      tags:
      - Processes
      - Processes
      summary: Execute evaluation
      description: 'Run evaluation: synchronously (small inputs) or, with `Prefer: respond-async`, as
        a job (201 and Location).'
      operationId: execute_evaluation
      security:
      - APIKeyHeader: []
      parameters:
      - name: prefer
        in: header
        required: false
        schema:
          anyOf:
          - type: string
            maxLength: 1000
          - nullable: true
          description: '`respond-async` for an asynchronous job'
          title: Prefer
        description: '`respond-async` for an asynchronous job'
      - name: Idempotency-Key
        in: header
        required: false
        schema:
          anyOf:
          - type: string
            minLength: 1
            maxLength: 200
          - nullable: true
          description: Resubmitting with the same key returns the same job
          title: Idempotency-Key
        description: Resubmitting with the same key returns the same job
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/Execute_EvaluationInputs_'
      responses:
        '200':
          description: The results (a document, or with response 'raw' the output itself)
          content:
            application/json:
              schema:
                type: object
            application/geo+json:
              schema:
                type: object
            image/png:
              schema:
                type: string
                format: binary
            image/tiff; application=geotiff:
              schema:
                type: string
                format: binary
        '500':
          description: Server error
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '201':
          description: 'Accepted: the job runs asynchronously'
          headers:
            Location:
              description: the job's URL
              schema:
                type: string
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/StatusInfo'
        '400':
          description: Bad request
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '401':
          description: No or unknown API key
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '403':
          description: Input refused
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '404':
          description: Not found
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '409':
          description: Conflict
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '413':
          description: Too large
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '422':
          description: Unprocessable input
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '429':
          description: Too many jobs queued
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
  /processes/{processID}/execution:
    post:
      tags:
      - Processes
      summary: Execute a process (unknown ids)
      description: Known processes have their own route above; any other id is answered 404.
      operationId: execute_unknown_processes__processID__execution_post
      parameters:
      - name: processID
        in: path
        required: true
        schema:
          type: string
          title: Processid
      responses:
        '404':
          description: Not found
          content:
            application/json:
              schema: {}
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '500':
          description: Server error
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '422':
          description: Validation Error
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HTTPValidationError'
  /jobs:
    get:
      tags:
      - Jobs
      summary: The caller's jobs
      description: A page of the caller's jobs, newest first, with next/prev links (OGC job-list filters).
      operationId: list_jobs_jobs_get
      security:
      - APIKeyHeader: []
      parameters:
      - name: status
        in: query
        required: false
        schema:
          type: array
          items:
            enum:
            - accepted
            - running
            - successful
            - failed
            - dismissed
            type: string
          description: only jobs in these states
          default: []
          title: Status
        description: only jobs in these states
      - name: processID
        in: query
        required: false
        schema:
          type: array
          items:
            type: string
          description: only jobs of these processes
          default: []
          title: Processid
        description: only jobs of these processes
      - name: type
        in: query
        required: false
        schema:
          type: array
          items:
            type: string
          description: only jobs of these types (all are `process`)
          default: []
          title: Type
        description: only jobs of these types (all are `process`)
      - name: datetime
        in: query
        required: false
        schema:
          anyOf:
          - type: string
            maxLength: 100
          - nullable: true
          description: only jobs created at this RFC 3339 instant or in this interval (`start/end`, `..`
            for an open end)
          title: Datetime
        description: only jobs created at this RFC 3339 instant or in this interval (`start/end`, `..`
          for an open end)
      - name: minDuration
        in: query
        required: false
        schema:
          anyOf:
          - type: integer
            maximum: 1000000000
            minimum: 0
          - nullable: true
          description: only jobs that ran at least this many seconds
          title: Minduration
        description: only jobs that ran at least this many seconds
      - name: maxDuration
        in: query
        required: false
        schema:
          anyOf:
          - type: integer
            maximum: 1000000000
            minimum: 0
          - nullable: true
          description: only jobs that ran at most this many seconds
          title: Maxduration
        description: only jobs that ran at most this many seconds
      - name: limit
        in: query
        required: false
        schema:
          type: integer
          maximum: 1000
          minimum: 1
          default: 50
          title: Limit
      - name: offset
        in: query
        required: false
        schema:
          type: integer
          maximum: 1000000000
          minimum: 0
          default: 0
          title: Offset
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/JobList'
        '500':
          description: Server error
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '400':
          description: Bad request
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '401':
          description: No or unknown API key
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '422':
          description: Unprocessable input
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
  /jobs/{jobId}:
    get:
      tags:
      - Jobs
      summary: A job's status
      description: Status, progress (%) and a message per stage.
      operationId: get_job_jobs__jobId__get
      security:
      - APIKeyHeader: []
      parameters:
      - name: jobId
        in: path
        required: true
        schema:
          type: string
          maxLength: 64
          description: the job's id
          title: Jobid
        description: the job's id
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/StatusInfo'
        '500':
          description: Server error
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '401':
          description: No or unknown API key
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '404':
          description: Not found
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '422':
          description: Validation Error
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HTTPValidationError'
    delete:
      tags:
      - Jobs
      summary: Dismiss a job
      description: Stop a queued or running job (its worker stops at its next heartbeat); delete its files
        and edits.
      operationId: dismiss_job_jobs__jobId__delete
      security:
      - APIKeyHeader: []
      parameters:
      - name: jobId
        in: path
        required: true
        schema:
          type: string
          maxLength: 64
          description: the job's id
          title: Jobid
        description: the job's id
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/StatusInfo'
        '500':
          description: Server error
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '401':
          description: No or unknown API key
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '404':
          description: Not found
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '422':
          description: Validation Error
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HTTPValidationError'
  /jobs/{jobId}/results:
    get:
      tags:
      - Jobs
      summary: A job's results
      description: JSON outputs inline, pictures as links (as the execute request asked).
      operationId: get_results_jobs__jobId__results_get
      security:
      - APIKeyHeader: []
      parameters:
      - name: jobId
        in: path
        required: true
        schema:
          type: string
          maxLength: 64
          description: the job's id
          title: Jobid
        description: the job's id
      responses:
        '200':
          description: The results document (or the raw output)
          content:
            application/json:
              schema:
                type: object
        '500':
          description: Server error
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '401':
          description: No or unknown API key
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '404':
          description: Not found
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '422':
          description: Unprocessable input
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
  /jobs/{jobId}/results/{output}:
    get:
      tags:
      - Jobs
      summary: One output file
      description: An output of a successful job as a file.
      operationId: get_output_jobs__jobId__results__output__get
      security:
      - APIKeyHeader: []
      parameters:
      - name: jobId
        in: path
        required: true
        schema:
          type: string
          maxLength: 64
          description: the job's id
          title: Jobid
        description: the job's id
      - name: output
        in: path
        required: true
        schema:
          type: string
          maxLength: 64
          title: Output
      responses:
        '200':
          description: The file
          content:
            application/json: {}
            application/geo+json: {}
            image/png: {}
            image/tiff; application=geotiff: {}
        '500':
          description: Server error
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '401':
          description: No or unknown API key
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '404':
          description: Not found
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '422':
          description: Validation Error
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HTTPValidationError'
  /jobs/{jobId}/products:
    get:
      tags:
      - Jobs
      summary: A job's display products
      description: 'What a map page draws: pictures in EPSG:3857 with their lon/lat bbox, layers as GeoJSON.'
      operationId: list_products_jobs__jobId__products_get
      security:
      - APIKeyHeader: []
      parameters:
      - name: jobId
        in: path
        required: true
        schema:
          type: string
          maxLength: 64
          description: the job's id
          title: Jobid
        description: the job's id
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ProductList'
        '500':
          description: Server error
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '401':
          description: No or unknown API key
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '404':
          description: Not found
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '422':
          description: Validation Error
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HTTPValidationError'
  /jobs/{jobId}/products/{name}:
    get:
      tags:
      - Jobs
      summary: One display product
      description: A product of a successful job as a file.
      operationId: get_product_jobs__jobId__products__name__get
      security:
      - APIKeyHeader: []
      parameters:
      - name: jobId
        in: path
        required: true
        schema:
          type: string
          maxLength: 64
          description: the job's id
          title: Jobid
        description: the job's id
      - name: name
        in: path
        required: true
        schema:
          type: string
          maxLength: 64
          title: Name
      responses:
        '200':
          description: The file
          content:
            image/png: {}
            application/geo+json: {}
            image/tiff; application=geotiff: {}
            application/geopackage+sqlite3: {}
            text/plain: {}
        '500':
          description: Server error
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '401':
          description: No or unknown API key
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '404':
          description: Not found
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '422':
          description: Validation Error
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HTTPValidationError'
  /v1/trace:
    post:
      tags:
      - Editing
      summary: Trace a road through points
      description: The least-cost road through two or more `[lon, lat]` points on the image (F*, then
        onto the ridge).
      operationId: trace_v1_trace_post
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/TraceRequest'
        required: true
      responses:
        '200':
          description: A GeoJSON Feature (LineString, lon/lat)
          content:
            application/geo+json:
              schema:
                properties:
                  type:
                    type: string
                    title: Type
                    enum:
                    - Feature
                  geometry:
                    $ref: '#/components/schemas/LineGeometry'
                  properties:
                    additionalProperties: true
                    type: object
                    title: Properties
                type: object
                required:
                - type
                - geometry
                - properties
                title: LineFeature
                description: 'A GeoJSON Feature with a LineString: what ``/v1/trace`` and ``/v1/follow``
                  answer.'
        '500':
          description: Server error
          content:
            application/problem+json:
              schema:
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
                type: object
                required:
                - type
                - title
                - status
                - detail
        '400':
          description: Bad request
          content:
            application/problem+json:
              schema:
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
                type: object
                required:
                - type
                - title
                - status
                - detail
        '401':
          description: No or unknown API key
          content:
            application/problem+json:
              schema:
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
                type: object
                required:
                - type
                - title
                - status
                - detail
        '403':
          description: Input refused
          content:
            application/problem+json:
              schema:
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
                type: object
                required:
                - type
                - title
                - status
                - detail
        '404':
          description: Not found
          content:
            application/problem+json:
              schema:
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
                type: object
                required:
                - type
                - title
                - status
                - detail
        '409':
          description: Conflict
          content:
            application/problem+json:
              schema:
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
                type: object
                required:
                - type
                - title
                - status
                - detail
        '413':
          description: Too large
          content:
            application/problem+json:
              schema:
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
                type: object
                required:
                - type
                - title
                - status
                - detail
        '422':
          description: Unprocessable input
          content:
            application/problem+json:
              schema:
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
                type: object
                required:
                - type
                - title
                - status
                - detail
      security:
      - APIKeyHeader: []
  /v1/follow:
    post:
      tags:
      - Editing
      summary: Follow a road from a seed
      description: Follow the road from `seed` (towards a point, or along an azimuth) until the road is
        lost.
      operationId: follow_v1_follow_post
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/FollowRequest'
        required: true
      responses:
        '200':
          description: A GeoJSON Feature (LineString, lon/lat)
          content:
            application/geo+json:
              schema:
                properties:
                  type:
                    type: string
                    title: Type
                    enum:
                    - Feature
                  geometry:
                    $ref: '#/components/schemas/LineGeometry'
                  properties:
                    additionalProperties: true
                    type: object
                    title: Properties
                type: object
                required:
                - type
                - geometry
                - properties
                title: LineFeature
                description: 'A GeoJSON Feature with a LineString: what ``/v1/trace`` and ``/v1/follow``
                  answer.'
        '500':
          description: Server error
          content:
            application/problem+json:
              schema:
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
                type: object
                required:
                - type
                - title
                - status
                - detail
        '400':
          description: Bad request
          content:
            application/problem+json:
              schema:
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
                type: object
                required:
                - type
                - title
                - status
                - detail
        '401':
          description: No or unknown API key
          content:
            application/problem+json:
              schema:
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
                type: object
                required:
                - type
                - title
                - status
                - detail
        '403':
          description: Input refused
          content:
            application/problem+json:
              schema:
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
                type: object
                required:
                - type
                - title
                - status
                - detail
        '404':
          description: Not found
          content:
            application/problem+json:
              schema:
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
                type: object
                required:
                - type
                - title
                - status
                - detail
        '409':
          description: Conflict
          content:
            application/problem+json:
              schema:
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
                type: object
                required:
                - type
                - title
                - status
                - detail
        '413':
          description: Too large
          content:
            application/problem+json:
              schema:
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
                type: object
                required:
                - type
                - title
                - status
                - detail
        '422':
          description: Unprocessable input
          content:
            application/problem+json:
              schema:
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
                type: object
                required:
                - type
                - title
                - status
                - detail
      security:
      - APIKeyHeader: []
  /jobs/{jobId}/graph:
    get:
      tags:
      - Editing
      summary: A road job's graph
      description: The caller's current version of the graph (or the one asked for); version 0 is the
        job's output.
      operationId: get_graph_jobs__jobId__graph_get
      security:
      - APIKeyHeader: []
      parameters:
      - name: jobId
        in: path
        required: true
        schema:
          type: string
          maxLength: 64
          description: the job's id
          title: Jobid
        description: the job's id
      - name: version
        in: query
        required: false
        schema:
          anyOf:
          - type: integer
            maximum: 1000000000
            minimum: 0
          - nullable: true
          description: 'default: current'
          title: Version
        description: 'default: current'
      - name: f
        in: query
        required: false
        schema:
          enum:
          - geojson
          - gpkg
          type: string
          description: the format
          default: geojson
          title: F
        description: the format
      responses:
        '200':
          description: The road graph (GeoJSON, or a GeoPackage with `f=gpkg`)
          headers:
            X-Graph-Version:
              description: the graph's version
              schema:
                type: integer
          content:
            application/geo+json:
              schema:
                type: object
            application/geopackage+sqlite3:
              schema:
                type: string
                format: binary
        '500':
          description: Server error
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '401':
          description: No or unknown API key
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '404':
          description: Not found
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '409':
          description: Conflict
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '422':
          description: Unprocessable input
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
  /jobs/{jobId}/graph/versions:
    get:
      tags:
      - Editing
      summary: The versions of a road job's graph
      description: Every version the caller made (oldest first), version 0 being the job's output.
      operationId: graph_versions_jobs__jobId__graph_versions_get
      security:
      - APIKeyHeader: []
      parameters:
      - name: jobId
        in: path
        required: true
        schema:
          type: string
          maxLength: 64
          description: the job's id
          title: Jobid
        description: the job's id
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/GraphVersions'
        '500':
          description: Server error
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '401':
          description: No or unknown API key
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '404':
          description: Not found
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '409':
          description: Conflict
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '422':
          description: Validation Error
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HTTPValidationError'
  /jobs/{jobId}/graph/edits:
    post:
      tags:
      - Editing
      summary: Edit a road job's graph
      description: 'Add (traced or straight), delete, move, join or split: a new version of the caller''s
        graph.'
      operationId: edit_graph_jobs__jobId__graph_edits_post
      security:
      - APIKeyHeader: []
      parameters:
      - name: jobId
        in: path
        required: true
        schema:
          type: string
          maxLength: 64
          description: the job's id
          title: Jobid
        description: the job's id
      requestBody:
        required: true
        content:
          application/json:
            schema:
              oneOf:
              - $ref: '#/components/schemas/AddEdge'
              - $ref: '#/components/schemas/DeleteEdge'
              - $ref: '#/components/schemas/MoveVertex'
              - $ref: '#/components/schemas/Join'
              - $ref: '#/components/schemas/SplitEdge'
              discriminator:
                propertyName: action
                mapping:
                  add_edge: '#/components/schemas/AddEdge'
                  delete_edge: '#/components/schemas/DeleteEdge'
                  move_vertex: '#/components/schemas/MoveVertex'
                  join: '#/components/schemas/Join'
                  split_edge: '#/components/schemas/SplitEdge'
              title: Body
      responses:
        '201':
          description: The new version and the graph at it
          headers:
            X-Graph-Version:
              description: the graph's version
              schema:
                type: integer
            Location:
              description: this version of the graph
              schema:
                type: string
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/EditResult'
        '500':
          description: Server error
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '400':
          description: Bad request
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '401':
          description: No or unknown API key
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '404':
          description: Not found
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '409':
          description: Conflict
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '422':
          description: Unprocessable input
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
  /jobs/{jobId}/graph/undo:
    post:
      tags:
      - Editing
      summary: Undo the last edit
      description: A new version with the graph as it was before the last edit (409 when there is none
        to undo).
      operationId: undo_jobs__jobId__graph_undo_post
      security:
      - APIKeyHeader: []
      parameters:
      - name: jobId
        in: path
        required: true
        schema:
          type: string
          maxLength: 64
          description: the job's id
          title: Jobid
        description: the job's id
      requestBody:
        content:
          application/json:
            schema:
              anyOf:
              - $ref: '#/components/schemas/UndoRequest'
              - nullable: true
              title: Body
      responses:
        '201':
          description: The new version and the graph at it
          headers:
            X-Graph-Version:
              description: the graph's version
              schema:
                type: integer
            Location:
              description: this version of the graph
              schema:
                type: string
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/EditResult'
        '500':
          description: Server error
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '401':
          description: No or unknown API key
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '404':
          description: Not found
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '409':
          description: Conflict
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '422':
          description: Unprocessable input
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
  /jobs/{jobId}/graph/evaluate:
    post:
      tags:
      - Editing
      summary: Evaluate the edited graph
      description: 'Completeness, correctness, quality, APLS… of the current version (or `version`) against
        a reference.


        The reference is the job''s own `reference` input unless the body names one.'
      operationId: evaluate_jobs__jobId__graph_evaluate_post
      security:
      - APIKeyHeader: []
      parameters:
      - name: jobId
        in: path
        required: true
        schema:
          type: string
          maxLength: 64
          description: the job's id
          title: Jobid
        description: the job's id
      requestBody:
        content:
          application/json:
            schema:
              anyOf:
              - $ref: '#/components/schemas/EvaluateRequest'
              - nullable: true
              title: Body
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                type: object
                additionalProperties: true
                title: Response Evaluate Jobs  Jobid  Graph Evaluate Post
          headers:
            X-Graph-Version:
              description: the graph's version
              schema:
                type: integer
        '500':
          description: Server error
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '400':
          description: Bad request
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '401':
          description: No or unknown API key
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '403':
          description: Input refused
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '404':
          description: Not found
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '409':
          description: Conflict
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '413':
          description: Too large
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '422':
          description: Unprocessable input
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
  /uploads:
    post:
      tags:
      - Uploads
      summary: Upload a file
      description: Stream a file (form field `file`) to the server; its `href` can be given as an input.
      operationId: upload_uploads_post
      requestBody:
        content:
          multipart/form-data:
            schema:
              properties:
                file:
                  type: string
                  format: binary
                  description: the file
              type: object
              required:
              - file
        required: true
      responses:
        '201':
          description: Successful Response
          headers:
            Location:
              schema:
                type: string
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/UploadInfo'
        '500':
          description: Server error
          content:
            application/problem+json:
              schema:
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
                type: object
                required:
                - type
                - title
                - status
                - detail
        '400':
          description: Bad request
          content:
            application/problem+json:
              schema:
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
                type: object
                required:
                - type
                - title
                - status
                - detail
        '401':
          description: No or unknown API key
          content:
            application/problem+json:
              schema:
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
                type: object
                required:
                - type
                - title
                - status
                - detail
        '413':
          description: Too large
          content:
            application/problem+json:
              schema:
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
                type: object
                required:
                - type
                - title
                - status
                - detail
        '415':
          description: Unsupported media type
          content:
            application/problem+json:
              schema:
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
                type: object
                required:
                - type
                - title
                - status
                - detail
      security:
      - APIKeyHeader: []
  /uploads/{uploadId}:
    get:
      tags:
      - Uploads
      summary: An upload
      description: What was uploaded (the file itself is only read by jobs).
      operationId: get_upload_uploads__uploadId__get
      security:
      - APIKeyHeader: []
      parameters:
      - name: uploadId
        in: path
        required: true
        schema:
          type: string
          maxLength: 64
          title: Uploadid
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/UploadInfo'
        '500':
          description: Server error
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '401':
          description: No or unknown API key
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '404':
          description: Not found
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '422':
          description: Validation Error
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HTTPValidationError'
    delete:
      tags:
      - Uploads
      summary: Delete an upload
      description: Remove an upload and its file (a queued job that names it fails to read it).
      operationId: delete_upload_uploads__uploadId__delete
      security:
      - APIKeyHeader: []
      parameters:
      - name: uploadId
        in: path
        required: true
        schema:
          type: string
          maxLength: 64
          title: Uploadid
      responses:
        '204':
          description: Successful Response
        '500':
          description: Server error
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '401':
          description: No or unknown API key
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '404':
          description: Not found
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '422':
          description: Validation Error
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HTTPValidationError'
  /v1/roads:
    post:
      tags:
      - Shortcuts
      summary: Road extraction, plain REST
      description: '`curl --json ''{"image": "/data/a.tif"}'' …/v1/roads > roads.geojson`; `Prefer: respond-async`
        for a job.


        The body is JSON (`Content-Type: application/json`); a form body is answered 415.'
      operationId: roads_v1_roads_post
      security:
      - APIKeyHeader: []
      parameters:
      - name: prefer
        in: header
        required: false
        schema:
          anyOf:
          - type: string
            maxLength: 1000
          - nullable: true
          description: '`respond-async` for an asynchronous job'
          title: Prefer
        description: '`respond-async` for an asynchronous job'
      - name: Idempotency-Key
        in: header
        required: false
        schema:
          anyOf:
          - type: string
            minLength: 1
            maxLength: 200
          - nullable: true
          description: Resubmitting with the same key returns the same job
          title: Idempotency-Key
        description: Resubmitting with the same key returns the same job
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/RoadsRequest'
      responses:
        '200':
          description: 'The road graph''s edges (the roads output: RFC 7946 GeoJSON, a LineString per
            edge whose from and to name its vertices)'
          content:
            application/geo+json:
              schema:
                description: A road graph, or one of its layers, as RFC 7946 GeoJSON with the ``delineate``
                  member.
                properties:
                  type:
                    default: FeatureCollection
                    title: Type
                    type: string
                    enum:
                    - FeatureCollection
                  features:
                    items:
                      additionalProperties: true
                      type: object
                    title: Features
                    type: array
                  delineate:
                    additionalProperties: true
                    title: Delineate
                    type: object
                required:
                - features
                title: RoadGraphOut
                type: object
        '500':
          description: Server error
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '201':
          description: 'Accepted: poll the Location'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/StatusInfo'
        '400':
          description: Bad request
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '401':
          description: No or unknown API key
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '403':
          description: Input refused
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '409':
          description: Conflict
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '413':
          description: Too large
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '422':
          description: Unprocessable input
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
        '429':
          description: Too many jobs queued
          content:
            application/problem+json:
              schema:
                type: object
                required:
                - type
                - title
                - status
                - detail
                properties:
                  type:
                    type: string
                  title:
                    type: string
                  status:
                    type: integer
                  detail:
                    type: string
components:
  schemas:
    AddEdge:
      properties:
        base_version:
          anyOf:
          - type: integer
            maximum: 1000000000.0
            minimum: 0.0
          - nullable: true
          title: Base Version
          description: The version this edit was made on; 409 when the graph has moved on since.
        action:
          type: string
          title: Action
          enum:
          - add_edge
        points:
          items:
            type: array
            maxItems: 2
            minItems: 2
            description: '[lon, lat] in WGS 84'
            items:
              anyOf:
              - type: number
                maximum: 180.0
                minimum: -180.0
              - type: number
                maximum: 90.0
                minimum: -90.0
          type: array
          maxItems: 200
          minItems: 2
          title: Points
        trace:
          type: boolean
          title: Trace
          description: Trace the road between the points on the image (else straight).
          default: true
      additionalProperties: false
      type: object
      required:
      - action
      - points
      title: AddEdge
      description: A new road through the points (traced on the job's image, or straight), noded into
        the graph.
    Conformance:
      properties:
        conformsTo:
          items:
            type: string
          type: array
          title: Conformsto
      type: object
      required:
      - conformsTo
      title: Conformance
      description: The conformance classes the service implements.
    DeleteEdge:
      properties:
        base_version:
          anyOf:
          - type: integer
            maximum: 1000000000.0
            minimum: 0.0
          - nullable: true
          title: Base Version
          description: The version this edit was made on; 409 when the graph has moved on since.
        action:
          type: string
          title: Action
          enum:
          - delete_edge
        edge_id:
          type: integer
          maximum: 9007199254740992.0
          minimum: 0.0
          title: Edge Id
          description: an edge_id or vertex_id of the graph
      additionalProperties: false
      type: object
      required:
      - action
      - edge_id
      title: DeleteEdge
      description: Delete an edge (and vertices left without an edge).
    EditResult:
      properties:
        version:
          type: integer
          title: Version
        graph:
          additionalProperties: true
          type: object
          title: Graph
      type: object
      required:
      - version
      - graph
      title: EditResult
      description: The version an edit (or undo) made, and the graph at it.
    EvaluateRequest:
      properties:
        reference:
          anyOf:
          - $ref: '#/components/schemas/Href'
          - nullable: true
          description: 'Reference road lines (default: the job''s reference).'
        dont_evaluate:
          anyOf:
          - $ref: '#/components/schemas/Href'
          - nullable: true
          description: Polygons left out of the evaluation.
        version:
          anyOf:
          - type: integer
            maximum: 1000000000.0
            minimum: 0.0
          - nullable: true
          title: Version
          description: 'Default: the current version.'
        tolerance:
          type: number
          maximum: 1000.0
          exclusiveMinimum: true
          title: Tolerance
          description: Buffer half-width in metres.
          default: 8.0
          minimum: 0.0
        apls_snap:
          type: number
          maximum: 1000.0
          exclusiveMinimum: true
          title: Apls Snap
          description: APLS control-point snap distance, metres.
          default: 4.0
          minimum: 0.0
      additionalProperties: false
      type: object
      title: EvaluateRequest
      description: '``POST /jobs/{id}/graph/evaluate`` (the body is optional).'
    EvaluationInputs:
      properties:
        derived:
          description: Derived road lines.
          x-media-type: application/geo+json
          allOf:
          - $ref: '#/components/schemas/Href'
        reference:
          description: Reference road lines.
          x-media-type: application/geo+json
          allOf:
          - $ref: '#/components/schemas/Href'
        dont_evaluate:
          anyOf:
          - $ref: '#/components/schemas/Href'
          - nullable: true
          description: Polygons left out of the evaluation.
          x-media-type: application/geo+json
          x-polygons: true
        tolerance:
          type: number
          maximum: 1000.0
          exclusiveMinimum: true
          title: Tolerance
          description: Buffer half-width in metres.
          default: 8.0
          minimum: 0.0
        apls_snap:
          type: number
          maximum: 1000.0
          exclusiveMinimum: true
          title: Apls Snap
          description: APLS control-point snap distance, metres.
          default: 4.0
          minimum: 0.0
      additionalProperties: false
      type: object
      required:
      - derived
      - reference
      title: EvaluationInputs
      description: 'Inputs of ``evaluation``: a derived road network scored against a reference.'
    Execute_EvaluationInputs_:
      properties:
        inputs:
          $ref: '#/components/schemas/EvaluationInputs'
        outputs:
          anyOf:
          - additionalProperties:
              $ref: '#/components/schemas/OutputSpec'
            type: object
          - nullable: true
          title: Outputs
          description: 'Outputs to return (default: all).'
        response:
          type: string
          enum:
          - document
          - raw
          title: Response
          description: A results document, or the one requested output as is.
          default: document
        subscriber:
          anyOf:
          - $ref: '#/components/schemas/Subscriber'
          - nullable: true
      additionalProperties: false
      type: object
      required:
      - inputs
      title: Execute[EvaluationInputs]
    Execute_RoadExtractionInputs_:
      properties:
        inputs:
          $ref: '#/components/schemas/RoadExtractionInputs'
        outputs:
          anyOf:
          - additionalProperties:
              $ref: '#/components/schemas/OutputSpec'
            type: object
          - nullable: true
          title: Outputs
          description: 'Outputs to return (default: all).'
        response:
          type: string
          enum:
          - document
          - raw
          title: Response
          description: A results document, or the one requested output as is.
          default: document
        subscriber:
          anyOf:
          - $ref: '#/components/schemas/Subscriber'
          - nullable: true
      additionalProperties: false
      type: object
      required:
      - inputs
      title: Execute[RoadExtractionInputs]
    Execute_StereoMatchingInputs_:
      properties:
        inputs:
          $ref: '#/components/schemas/StereoMatchingInputs'
        outputs:
          anyOf:
          - additionalProperties:
              $ref: '#/components/schemas/OutputSpec'
            type: object
          - nullable: true
          title: Outputs
          description: 'Outputs to return (default: all).'
        response:
          type: string
          enum:
          - document
          - raw
          title: Response
          description: A results document, or the one requested output as is.
          default: document
        subscriber:
          anyOf:
          - $ref: '#/components/schemas/Subscriber'
          - nullable: true
      additionalProperties: false
      type: object
      required:
      - inputs
      title: Execute[StereoMatchingInputs]
    FollowRequest:
      properties:
        image:
          anyOf:
          - $ref: '#/components/schemas/Href'
          - nullable: true
          description: The orthophoto (a path under a data root, or an upload).
        job:
          anyOf:
          - type: string
            maxLength: 64
            minLength: 1
          - nullable: true
          title: Job
          description: 'A finished road-extraction job: its input image.'
        seed:
          type: array
          maxItems: 2
          minItems: 2
          title: Seed
          description: A point on the road.
          items:
            anyOf:
            - type: number
              maximum: 180.0
              minimum: -180.0
            - type: number
              maximum: 90.0
              minimum: -90.0
        towards:
          anyOf:
          - type: array
            maxItems: 2
            minItems: 2
            description: '[lon, lat] in WGS 84'
            items:
              anyOf:
              - type: number
                maximum: 180.0
                minimum: -180.0
              - type: number
                maximum: 90.0
                minimum: -90.0
          - nullable: true
          title: Towards
          description: A point ahead along the road (gives the direction).
        direction_deg:
          anyOf:
          - type: number
            maximum: 360.0
            minimum: -360.0
          - nullable: true
          title: Direction Deg
          description: Or the direction as an azimuth, degrees clockwise from north.
        max_length:
          type: number
          maximum: 5000.0
          minimum: 10.0
          title: Max Length
          description: Stop after this many metres.
          default: 2000.0
      additionalProperties: false
      type: object
      required:
      - seed
      title: FollowRequest
      description: '``POST /v1/follow``: follow a road from a seed until the road is lost.'
    GraphVersions:
      properties:
        versions:
          items:
            $ref: '#/components/schemas/VersionInfo'
          type: array
          title: Versions
        current:
          type: integer
          title: Current
      type: object
      required:
      - versions
      - current
      title: GraphVersions
      description: The caller's versions of a job's graph; ``current`` is the one ``GET /graph`` returns.
    HTTPValidationError:
      properties:
        detail:
          items:
            $ref: '#/components/schemas/ValidationError'
          type: array
          title: Detail
      type: object
      title: HTTPValidationError
    Href:
      properties:
        href:
          type: string
          maxLength: 67108864
          minLength: 1
          title: Href
          description: 'A path or file:// URL under a data root, an upload''s href, or the file itself
            as a data: URL (RFC 2397, base64).'
        type:
          anyOf:
          - type: string
            maxLength: 200
          - nullable: true
          title: Type
          description: Media type (informative).
      additionalProperties: false
      type: object
      required:
      - href
      title: Href
      description: 'A file by reference (OGC qualified input value ``{"href": ..., "type": ...}``).'
    InputDescription:
      properties:
        title:
          type: string
          title: Title
        description:
          type: string
          title: Description
        minOccurs:
          type: integer
          title: Minoccurs
          default: 1
        maxOccurs:
          anyOf:
          - type: integer
          - type: string
            enum:
            - unbounded
          title: Maxoccurs
          default: 1
        schema:
          additionalProperties: true
          type: object
          title: Schema
      type: object
      required:
      - title
      - description
      - schema
      title: InputDescription
      description: One input of a process (OGC ``inputDescription.yaml``).
    JobList:
      properties:
        jobs:
          items:
            $ref: '#/components/schemas/StatusInfo'
          type: array
          title: Jobs
        numberMatched:
          type: integer
          title: Numbermatched
        links:
          items:
            $ref: '#/components/schemas/Link'
          type: array
          title: Links
      type: object
      required:
      - jobs
      - numberMatched
      - links
      title: JobList
      description: A page of jobs, newest first.
    Join:
      properties:
        base_version:
          anyOf:
          - type: integer
            maximum: 1000000000.0
            minimum: 0.0
          - nullable: true
          title: Base Version
          description: The version this edit was made on; 409 when the graph has moved on since.
        action:
          type: string
          title: Action
          enum:
          - join
        a:
          type: integer
          maximum: 9007199254740992.0
          minimum: 0.0
          title: A
          description: an edge_id or vertex_id of the graph
        b:
          type: integer
          maximum: 9007199254740992.0
          minimum: 0.0
          title: B
          description: an edge_id or vertex_id of the graph
        trace:
          type: boolean
          title: Trace
          description: Trace the road between the two vertices (else straight).
          default: false
      additionalProperties: false
      type: object
      required:
      - action
      - a
      - b
      title: Join
      description: Join two vertices with a new edge (straight, or traced on the image).
    LandingPage:
      properties:
        title:
          type: string
          title: Title
        description:
          type: string
          title: Description
        links:
          items:
            $ref: '#/components/schemas/Link'
          type: array
          title: Links
      type: object
      required:
      - title
      - description
      - links
      title: LandingPage
      description: The landing page.
    Link:
      properties:
        href:
          type: string
          title: Href
        rel:
          anyOf:
          - type: string
          - nullable: true
          title: Rel
        type:
          anyOf:
          - type: string
          - nullable: true
          title: Type
        title:
          anyOf:
          - type: string
          - nullable: true
          title: Title
      type: object
      required:
      - href
      title: Link
      description: A web link (OGC ``link.yaml``); members without a value are left out, not ``null``.
    MoveVertex:
      properties:
        base_version:
          anyOf:
          - type: integer
            maximum: 1000000000.0
            minimum: 0.0
          - nullable: true
          title: Base Version
          description: The version this edit was made on; 409 when the graph has moved on since.
        action:
          type: string
          title: Action
          enum:
          - move_vertex
        vertex_id:
          type: integer
          maximum: 9007199254740992.0
          minimum: 0.0
          title: Vertex Id
          description: an edge_id or vertex_id of the graph
        to:
          type: array
          maxItems: 2
          minItems: 2
          title: To
          description: '[lon, lat] in WGS 84'
          items:
            anyOf:
            - type: number
              maximum: 180.0
              minimum: -180.0
            - type: number
              maximum: 90.0
              minimum: -90.0
      additionalProperties: false
      type: object
      required:
      - action
      - vertex_id
      - to
      title: MoveVertex
      description: Move a vertex; its edges' ends follow.
    OutputDescription:
      properties:
        title:
          type: string
          title: Title
        description:
          type: string
          title: Description
        schema:
          additionalProperties: true
          type: object
          title: Schema
      type: object
      required:
      - title
      - description
      - schema
      title: OutputDescription
      description: One output of a process (OGC ``outputDescription.yaml``).
    OutputFormat:
      properties:
        mediaType:
          anyOf:
          - type: string
            maxLength: 200
          - nullable: true
          title: Mediatype
        encoding:
          anyOf:
          - type: string
            maxLength: 100
          - nullable: true
          title: Encoding
        schema:
          anyOf:
          - type: string
          - additionalProperties: true
            type: object
          - nullable: true
          title: Schema
      additionalProperties: false
      type: object
      title: OutputFormat
      description: The format asked of an output (OGC ``format.yaml``); each output has one media type.
    OutputSpec:
      properties:
        transmissionMode:
          anyOf:
          - type: string
            enum:
            - value
            - reference
          - nullable: true
          title: Transmissionmode
          description: 'Inline value (a picture as base64) or a link (default: JSON inline, pictures by
            link).'
        format:
          anyOf:
          - $ref: '#/components/schemas/OutputFormat'
          - nullable: true
          description: The output's media type (it has one).
      additionalProperties: false
      type: object
      title: OutputSpec
      description: How one output is returned.
    ProblemType:
      properties:
        type:
          type: string
          title: Type
        title:
          type: string
          title: Title
        status:
          type: integer
          title: Status
          description: the HTTP status a problem of this type usually has
        description:
          type: string
          title: Description
      type: object
      required:
      - type
      - title
      - status
      - description
      title: ProblemType
      description: 'A problem type of the service: the ``type`` of its problem+json answers.'
    ProcessDescription:
      properties:
        id:
          type: string
          title: Id
        title:
          type: string
          title: Title
        description:
          type: string
          title: Description
        version:
          type: string
          title: Version
        keywords:
          items:
            type: string
          type: array
          title: Keywords
        jobControlOptions:
          items:
            type: string
          type: array
          title: Jobcontroloptions
        outputTransmission:
          items:
            type: string
          type: array
          title: Outputtransmission
        links:
          items:
            $ref: '#/components/schemas/Link'
          type: array
          title: Links
        inputs:
          additionalProperties:
            $ref: '#/components/schemas/InputDescription'
          type: object
          title: Inputs
        outputs:
          additionalProperties:
            $ref: '#/components/schemas/OutputDescription'
          type: object
          title: Outputs
      type: object
      required:
      - id
      - title
      - description
      - version
      - jobControlOptions
      - outputTransmission
      - links
      - inputs
      - outputs
      title: ProcessDescription
      description: A process with its inputs and outputs.
    ProcessList:
      properties:
        processes:
          items:
            $ref: '#/components/schemas/ProcessSummary'
          type: array
          title: Processes
        links:
          items:
            $ref: '#/components/schemas/Link'
          type: array
          title: Links
      type: object
      required:
      - processes
      - links
      title: ProcessList
      description: Every process.
    ProcessSummary:
      properties:
        id:
          type: string
          title: Id
        title:
          type: string
          title: Title
        description:
          type: string
          title: Description
        version:
          type: string
          title: Version
        keywords:
          items:
            type: string
          type: array
          title: Keywords
        jobControlOptions:
          items:
            type: string
          type: array
          title: Jobcontroloptions
        outputTransmission:
          items:
            type: string
          type: array
          title: Outputtransmission
        links:
          items:
            $ref: '#/components/schemas/Link'
          type: array
          title: Links
      type: object
      required:
      - id
      - title
      - description
      - version
      - jobControlOptions
      - outputTransmission
      - links
      title: ProcessSummary
      description: A process in the list.
    Product:
      properties:
        href:
          type: string
          title: Href
        type:
          type: string
          title: Type
        title:
          type: string
          title: Title
        bbox:
          anyOf:
          - items:
              type: number
            type: array
            maxItems: 4
            minItems: 4
          - nullable: true
          title: Bbox
          description: west, south, east, north (degrees) of a picture
      type: object
      required:
      - href
      - type
      - title
      title: Product
      description: A display product of a job (a picture or a layer the viewer draws).
    ProductList:
      properties:
        products:
          additionalProperties:
            $ref: '#/components/schemas/Product'
          type: object
          title: Products
      type: object
      required:
      - products
      title: ProductList
      description: A job's display products by name (image, mask, segs, reference, evaluation, gpkg, ...).
    RoadExtractionInputs:
      properties:
        image:
          description: The orthophoto (GeoTIFF/COG with a CRS, 1–4 bands).
          x-media-type: image/tiff; application=geotiff
          allOf:
          - $ref: '#/components/schemas/Href'
        images:
          items:
            $ref: '#/components/schemas/Href'
          type: array
          maxItems: 16
          title: Images
          description: More orthophotos of the same ground (used by the 3-D refinement; needs dem).
          x-media-type: image/tiff; application=geotiff
        dem:
          anyOf:
          - $ref: '#/components/schemas/Href'
          - nullable: true
          description: 'Digital elevation model: adds the 3-D refinement (HRA).'
          x-media-type: image/tiff; application=geotiff
        dsm:
          anyOf:
          - $ref: '#/components/schemas/Href'
          - nullable: true
          description: Digital surface model (canopy and buildings; needs dem).
          x-media-type: image/tiff; application=geotiff
        reference:
          anyOf:
          - $ref: '#/components/schemas/Href'
          - nullable: true
          description: 'Reference road lines: the report gets the scores.'
          x-media-type: application/geo+json
        detector:
          anyOf:
          - type: string
            enum:
            - auto
            - learned
            - classic
          - $ref: '#/components/schemas/Href'
          title: Detector
          description: 'Road evidence: auto (the learned model for images of 1.5 m or finer, else the
            classic line detector), learned, classic, or an ONNX road model file.'
          default: auto
          x-media-type: application/onnx
        resolution:
          anyOf:
          - type: number
            maximum: 8.0
            minimum: 1.0
          - nullable: true
          title: Resolution
          description: LD ground resolution, metres per pixel (1–8 with the learned detector, 2–8 with
            the classic one); default 1 with the learned detector, 4 with the classic one.
        views:
          type: integer
          enum:
          - 1
          - 2
          - 4
          - 8
          title: Views
          description: 'Learned detector: flips and quarter turns of each tile its probability is averaged
            over; 8 is the better evidence, about seven times slower than 1.'
          default: 1
        operating_point:
          type: string
          enum:
          - conservative
          - balanced
          - complete
          title: Operating Point
          description: Trade completeness for correctness.
          default: balanced
        augmented:
          type: boolean
          title: Augmented
          description: The augmented linker (focused search along dead ends).
          default: true
        second_resolution:
          anyOf:
          - type: number
            maximum: 8.0
            minimum: 2.0
          - nullable: true
          title: Second Resolution
          description: Also delineate at this resolution (conservative) and superimpose.
        dem_units:
          anyOf:
          - type: string
            enum:
            - m
            - ft
            - us-ft
          - nullable: true
          title: Dem Units
          description: Vertical unit of the DEM and DSM (needs dem); default from their CRS.
      additionalProperties: false
      type: object
      required:
      - image
      title: RoadExtractionInputs
      description: 'Inputs of ``road-extraction``: LD → SF → SNL, plus HRA when a DEM is given.'
    RoadsRequest:
      properties:
        image:
          type: string
          maxLength: 4096
          minLength: 1
          title: Image
          description: Path under a data root, or an upload href.
        images:
          items:
            type: string
          type: array
          maxItems: 16
          title: Images
        dem:
          anyOf:
          - type: string
            maxLength: 4096
            minLength: 1
          - nullable: true
          title: Dem
        dsm:
          anyOf:
          - type: string
            maxLength: 4096
            minLength: 1
          - nullable: true
          title: Dsm
        reference:
          anyOf:
          - type: string
            maxLength: 4096
            minLength: 1
          - nullable: true
          title: Reference
        resolution:
          anyOf:
          - type: number
            maximum: 8.0
            minimum: 1.0
          - nullable: true
          title: Resolution
        second_resolution:
          anyOf:
          - type: number
            maximum: 8.0
            minimum: 2.0
          - nullable: true
          title: Second Resolution
        operating_point:
          type: string
          enum:
          - conservative
          - balanced
          - complete
          title: Operating Point
          default: balanced
        detector:
          type: string
          maxLength: 4096
          minLength: 1
          title: Detector
          description: auto, learned, classic, or a model file (data root or upload).
          default: auto
        views:
          type: integer
          enum:
          - 1
          - 2
          - 4
          - 8
          title: Views
          description: 'Learned detector: flips and quarter turns averaged.'
          default: 1
      additionalProperties: false
      type: object
      required:
      - image
      title: RoadsRequest
      description: '``POST /v1/roads``: the road-extraction inputs with files as plain strings.'
    SplitEdge:
      properties:
        base_version:
          anyOf:
          - type: integer
            maximum: 1000000000.0
            minimum: 0.0
          - nullable: true
          title: Base Version
          description: The version this edit was made on; 409 when the graph has moved on since.
        action:
          type: string
          title: Action
          enum:
          - split_edge
        edge_id:
          type: integer
          maximum: 9007199254740992.0
          minimum: 0.0
          title: Edge Id
          description: an edge_id or vertex_id of the graph
        at:
          type: array
          maxItems: 2
          minItems: 2
          title: At
          description: '[lon, lat] in WGS 84'
          items:
            anyOf:
            - type: number
              maximum: 180.0
              minimum: -180.0
            - type: number
              maximum: 90.0
              minimum: -90.0
      additionalProperties: false
      type: object
      required:
      - action
      - edge_id
      - at
      title: SplitEdge
      description: Split an edge at its point nearest to `at` (a new vertex there).
    StageInfo:
      properties:
        stage:
          type: string
          title: Stage
        progress:
          type: integer
          maximum: 100.0
          minimum: 0.0
          title: Progress
        message:
          type: string
          title: Message
          default: ''
      type: object
      required:
      - stage
      - progress
      title: StageInfo
      description: Progress of one stage of a job.
    StatusInfo:
      properties:
        jobID:
          type: string
          title: Jobid
        processID:
          type: string
          title: Processid
        type:
          type: string
          title: Type
          default: process
          enum:
          - process
        status:
          type: string
          enum:
          - accepted
          - running
          - successful
          - failed
          - dismissed
          title: Status
        message:
          anyOf:
          - type: string
          - nullable: true
          title: Message
        created:
          anyOf:
          - type: string
          - nullable: true
          title: Created
        started:
          anyOf:
          - type: string
          - nullable: true
          title: Started
        finished:
          anyOf:
          - type: string
          - nullable: true
          title: Finished
        updated:
          anyOf:
          - type: string
          - nullable: true
          title: Updated
        progress:
          anyOf:
          - type: integer
            maximum: 100.0
            minimum: 0.0
          - nullable: true
          title: Progress
        attempts:
          type: integer
          title: Attempts
          default: 0
        stages:
          items:
            $ref: '#/components/schemas/StageInfo'
          type: array
          title: Stages
        links:
          items:
            $ref: '#/components/schemas/Link'
          type: array
          title: Links
      type: object
      required:
      - jobID
      - processID
      - status
      title: StatusInfo
      description: A job's status (OGC ``statusInfo.yaml``), with the stages it went through.
    StereoMatchingInputs:
      properties:
        left:
          description: Left image of the pair (a CRS is not needed).
          x-crs: false
          x-media-type: image/tiff; application=geotiff
          allOf:
          - $ref: '#/components/schemas/Href'
        right:
          description: Right image of the pair.
          x-crs: false
          x-media-type: image/tiff; application=geotiff
          allOf:
          - $ref: '#/components/schemas/Href'
        fundamental:
          anyOf:
          - items:
              type: number
            type: array
            maxItems: 9
            minItems: 9
          - nullable: true
          title: Fundamental
          description: Fundamental matrix, row by row (9 numbers; x_rightᵀ F x_left = 0). When absent
            the pair is taken as rectified (conjugates on the same row) and F is estimated from the matches.
        dense:
          type: boolean
          title: Dense
          description: Also compute the dense disparity.
          default: true
        matches:
          anyOf:
          - type: string
            enum:
            - auto
          - type: integer
            maximum: 100000.0
            minimum: 1.0
          title: Matches
          description: 'N, the initial matches sought in order of increasing ambiguity; auto: one per
            candidate that passes the uniqueness test, so N follows the pair''s area and texture.'
          default: auto
      additionalProperties: false
      type: object
      required:
      - left
      - right
      title: StereoMatchingInputs
      description: 'Inputs of ``stereo-matching``: certified correspondences and a dense disparity.'
    Subscriber:
      properties:
        successUri:
          anyOf:
          - type: string
            maxLength: 2083
            minLength: 1
            format: uri
          - nullable: true
          title: Successuri
          description: Gets the results document.
        inProgressUri:
          anyOf:
          - type: string
            maxLength: 2083
            minLength: 1
            format: uri
          - nullable: true
          title: Inprogressuri
          description: Gets the status when the job starts.
        failedUri:
          anyOf:
          - type: string
            maxLength: 2083
            minLength: 1
            format: uri
          - nullable: true
          title: Faileduri
          description: Gets the status when the job fails.
      additionalProperties: false
      type: object
      title: Subscriber
      description: 'Completion callbacks (OGC ``subscriber``): POSTed, retried with back-off.'
    TraceRequest:
      properties:
        image:
          anyOf:
          - $ref: '#/components/schemas/Href'
          - nullable: true
          description: The orthophoto (a path under a data root, or an upload).
        job:
          anyOf:
          - type: string
            maxLength: 64
            minLength: 1
          - nullable: true
          title: Job
          description: 'A finished road-extraction job: its input image.'
        points:
          items:
            type: array
            maxItems: 2
            minItems: 2
            description: '[lon, lat] in WGS 84'
            items:
              anyOf:
              - type: number
                maximum: 180.0
                minimum: -180.0
              - type: number
                maximum: 90.0
                minimum: -90.0
          type: array
          maxItems: 100
          minItems: 2
          title: Points
          description: Clicked points, in order.
        resolution:
          anyOf:
          - type: number
            maximum: 100.0
            minimum: 0.1
          - nullable: true
          title: Resolution
          description: 'Trace at this ground resolution, metres (default: the image''s).'
      additionalProperties: false
      type: object
      required:
      - points
      title: TraceRequest
      description: '``POST /v1/trace``: the least-cost road through two or more points.'
    UndoRequest:
      properties:
        base_version:
          anyOf:
          - type: integer
            maximum: 1000000000.0
            minimum: 0.0
          - nullable: true
          title: Base Version
          description: The version this edit was made on; 409 when the graph has moved on since.
      additionalProperties: false
      type: object
      title: UndoRequest
      description: '``POST /jobs/{id}/graph/undo`` (the body is optional).'
    UploadInfo:
      properties:
        id:
          type: string
          title: Id
        href:
          type: string
          title: Href
        filename:
          type: string
          title: Filename
        size:
          type: integer
          title: Size
        created:
          type: string
          title: Created
      type: object
      required:
      - id
      - href
      - filename
      - size
      - created
      title: UploadInfo
      description: 'A stored upload: give its ``href`` as a file input.'
    ValidationError:
      properties:
        loc:
          items:
            anyOf:
            - type: string
            - type: integer
          type: array
          title: Location
        msg:
          type: string
          title: Message
        type:
          type: string
          title: Error Type
        input:
          title: Input
        ctx:
          type: object
          title: Context
      type: object
      required:
      - loc
      - msg
      - type
      title: ValidationError
    VersionInfo:
      properties:
        version:
          type: integer
          title: Version
        action:
          type: string
          title: Action
          description: original, add_edge, delete_edge, move_vertex, join, split_edge, undo
        created:
          anyOf:
          - type: string
          - nullable: true
          title: Created
        edges:
          type: integer
          title: Edges
        detail:
          additionalProperties: true
          type: object
          title: Detail
      type: object
      required:
      - version
      - action
      - created
      - edges
      title: VersionInfo
      description: One version of a job's graph.
    LineGeometry:
      properties:
        type:
          type: string
          title: Type
          enum:
          - LineString
        coordinates:
          items:
            items:
              type: number
            type: array
          type: array
          title: Coordinates
      type: object
      required:
      - type
      - coordinates
      title: LineGeometry
      description: A GeoJSON LineString (lon/lat).
  securitySchemes:
    APIKeyHeader:
      type: apiKey
      description: An API key from DELINEATE_API_KEYS (not needed when none is set).
      in: header
      name: X-API-Key
